#pragma once
// Scaling a rigid motion: what a camera moving at a constant velocity does in a share of the
// time it took for a measured motion, for carrying a pose between two instants (a depth image
// taken a little after its colour image).

#include <Eigen/Geometry>

namespace relume::geometry {

// `motion` scaled to a share f of itself (f may be negative, or above 1): the same rotation
// axis with f times the angle, and f times the translation. For the inter-frame motions it is
// used on (centimetres, degrees) it differs from scaling the screw motion by far less than a
// depth camera's noise. A non-finite f or motion gives the identity.
Eigen::Isometry3d ScaleMotion(const Eigen::Isometry3d& motion, double f);

}  // namespace relume::geometry
