#pragma once
// Small analytic scenes for geometry tests and benchmarks.

#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "lib/core/triangle_mesh.h"
#include "lib/geometry/embree_scene.h"
#include "lib/geometry/pixel_rays.h"
#include "lib/geometry/primitive_meshes.h"

namespace relume::test {

using geometry::AddBox;
using geometry::UvSphere;
// A 4 x 5 x 2.6 m room (inward-facing walls) with a table, a cabinet and a crate: enough
// structure to constrain all six pose directions from most views.
core::TriangleMesh FurnishedRoom();
// world_from_camera at position p, looking along yaw (about world z, 0 = +x) and pitch (up > 0),
// optical axes (x right, y down, z forward), world z up.
Eigen::Isometry3d LookFrom(const Eigen::Vector3d& p, double yaw, double pitch);
// Each triangle cut into four at its edge midpoints, `rounds` times over; the new vertices are
// not shared (a fused mesh's triangles meet only by position).
core::TriangleMesh Subdivided(core::TriangleMesh mesh, int rounds);
// Depth of the scene as a sensor would store it: 16-bit at 5000 units per metre, 0 beyond 13 m.
cv::Mat RenderDepth(const geometry::EmbreeScene& scene, const geometry::PixelRayTable& table,
                    const Eigen::Isometry3d& world_from_camera);

}  // namespace relume::test
