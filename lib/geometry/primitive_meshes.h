#pragma once
// Primitive triangle meshes: what analytic test scenes, the embedded default scene and virtual
// scene files are built from.

#include <Eigen/Core>

#include "lib/core/triangle_mesh.h"

namespace relume::geometry {

// Appends an axis-aligned box [lo, hi]; faces point outwards.
void AddBox(core::TriangleMesh* m, const Eigen::Vector3f& lo, const Eigen::Vector3f& hi);
// A sphere of the given radius tessellated into a UV grid (segments around, segments/2 rings).
core::TriangleMesh UvSphere(const Eigen::Vector3f& centre, float radius, int segments);

}  // namespace relume::geometry
