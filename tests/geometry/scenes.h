#pragma once
// Small analytic scenes for geometry tests and benchmarks.

#include <Eigen/Geometry>

#include "lib/geometry/triangle_mesh.h"

namespace relume::test {

// Appends an axis-aligned box [lo, hi]; faces point outwards.
void AddBox(geometry::TriangleMesh* m, const Eigen::Vector3f& lo, const Eigen::Vector3f& hi);
// A 4 x 5 x 2.6 m room (inward-facing walls) with a table, a cabinet and a crate: enough
// structure to constrain all six pose directions from most views.
geometry::TriangleMesh FurnishedRoom();
// A sphere of the given radius tessellated into a UV grid.
geometry::TriangleMesh UvSphere(const Eigen::Vector3f& centre, float radius, int segments);
// world_from_camera at position p, looking along yaw (about world z, 0 = +x) and pitch (up > 0),
// optical axes (x right, y down, z forward), world z up.
Eigen::Isometry3d LookFrom(const Eigen::Vector3d& p, double yaw, double pitch);

}  // namespace relume::test
