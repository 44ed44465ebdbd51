#pragma once
// How far one mesh lies from another: points spread uniformly by area over `from` (seeded, so
// repeatable), each point's distance to the closest point of `to` (Open3D's RaycastingScene,
// Embree's point query underneath). For a fused mesh against a given one, the distances cover
// exactly the surfaces the scan saw.

#include <cstddef>
#include <cstdint>

#include "lib/core/triangle_mesh.h"

namespace relume::geometry {

struct MeshDistanceStats {
  size_t points = 0;
  double median_m = 0, mean_m = 0, p90_m = 0, max_m = 0;
  double area_m2 = 0;  // of `from`
  // Shares of the points within 1, 2 and 5 cm.
  double within_1cm = 0, within_2cm = 0, within_5cm = 0;
};

// Throws std::invalid_argument when `from` has no area or `to` no triangle.
MeshDistanceStats MeshToMeshDistance(const core::TriangleMesh& from, const core::TriangleMesh& to,
                                     size_t points = 200000, uint64_t seed = 1);

}  // namespace relume::geometry
