#include "lib/geometry/mesh_distance.h"

#include <algorithm>
#include <random>
#include <stdexcept>
#include <vector>

#include <open3d/core/Tensor.h>
#include <open3d/t/geometry/RaycastingScene.h>

namespace relume::geometry {

MeshDistanceStats MeshToMeshDistance(const core::TriangleMesh& from, const core::TriangleMesh& to,
                                     size_t points, uint64_t seed) {
  if (to.triangles.empty())
    throw std::invalid_argument("mesh distance: the target has no triangle");
  std::vector<double> cdf;
  double total = 0;
  for (const auto& t : from.triangles) {
    const Eigen::Vector3f& a = from.vertices[t[0]];
    total += 0.5 * (from.vertices[t[1]] - a).cross(from.vertices[t[2]] - a).norm();
    cdf.push_back(total);
  }
  if (!(total > 0) || points == 0) {
    throw std::invalid_argument("mesh distance: the source mesh has no area");
  }
  std::mt19937_64 gen(seed);
  std::uniform_real_distribution<double> U(0, 1);
  std::vector<float> query(points * 3);
  for (size_t i = 0; i < points; ++i) {
    const size_t j = std::min<size_t>(
        cdf.size() - 1, std::lower_bound(cdf.begin(), cdf.end(), U(gen) * total) - cdf.begin());
    const auto& t = from.triangles[j];
    double u = U(gen), v = U(gen);
    if (u + v > 1) u = 1 - u, v = 1 - v;
    const Eigen::Vector3f& a = from.vertices[t[0]];
    const Eigen::Vector3f p = a + static_cast<float>(u) * (from.vertices[t[1]] - a) +
                              static_cast<float>(v) * (from.vertices[t[2]] - a);
    std::copy(p.data(), p.data() + 3, query.begin() + 3 * i);
  }
  namespace o3c = open3d::core;
  std::vector<float> tv;
  std::vector<uint32_t> ti;
  for (const auto& v : to.vertices) tv.insert(tv.end(), {v.x(), v.y(), v.z()});
  for (const auto& t : to.triangles) {
    ti.insert(ti.end(), {static_cast<uint32_t>(t[0]), static_cast<uint32_t>(t[1]),
                         static_cast<uint32_t>(t[2])});
  }
  open3d::t::geometry::RaycastingScene scene;
  scene.AddTriangles(o3c::Tensor(tv, {static_cast<int64_t>(to.vertices.size()), 3}, o3c::Float32),
                     o3c::Tensor(ti, {static_cast<int64_t>(to.triangles.size()), 3}, o3c::UInt32));
  const o3c::Tensor d =
      scene.ComputeDistance(o3c::Tensor(query, {static_cast<int64_t>(points), 3}, o3c::Float32));
  std::vector<float> dist = d.ToFlatVector<float>();
  MeshDistanceStats s;
  s.points = points;
  s.area_m2 = total;
  double sum = 0;
  size_t c1 = 0, c2 = 0, c5 = 0;
  for (float x : dist) {
    sum += x;
    c1 += x <= 0.01f, c2 += x <= 0.02f, c5 += x <= 0.05f;
  }
  const double n = static_cast<double>(points);
  s.mean_m = sum / n;
  s.within_1cm = c1 / n, s.within_2cm = c2 / n, s.within_5cm = c5 / n;
  std::sort(dist.begin(), dist.end());
  s.median_m = dist[points / 2];
  s.p90_m = dist[std::min(points - 1, points * 9 / 10)];
  s.max_m = dist.back();
  return s;
}

}  // namespace relume::geometry
