#include "tests/geometry/scenes.h"

#include <array>
#include <cmath>
#include <vector>

#include "lib/geometry/surface_sampler.h"

namespace relume::test {

core::TriangleMesh FurnishedRoom() {
  core::TriangleMesh m;
  m.source = "furnished_room";
  AddBox(&m, {-2.0f, -2.5f, 0.0f}, {2.0f, 2.5f, 2.6f});    // walls, floor, ceiling
  for (auto& t : m.triangles) std::swap(t[1], t[2]);       // face inwards
  AddBox(&m, {-0.6f, -0.4f, 0.0f}, {0.6f, 0.4f, 0.75f});   // table
  AddBox(&m, {1.4f, 1.2f, 0.0f}, {2.0f, 2.3f, 1.8f});      // cabinet against a wall
  AddBox(&m, {-1.8f, -2.2f, 0.0f}, {-1.3f, -1.7f, 0.5f});  // crate in a corner
  AddBox(&m, {-2.0f, 0.5f, 0.9f}, {-1.9f, 1.5f, 1.7f});    // a picture frame
  return m;
}

Eigen::Isometry3d LookFrom(const Eigen::Vector3d& p, double yaw, double pitch) {
  const Eigen::Vector3d forward(std::cos(pitch) * std::cos(yaw), std::cos(pitch) * std::sin(yaw),
                                std::sin(pitch));
  const Eigen::Vector3d right = forward.cross(Eigen::Vector3d::UnitZ()).normalized();
  const Eigen::Vector3d down = forward.cross(right);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear().col(0) = right;
  T.linear().col(1) = down;
  T.linear().col(2) = forward;
  T.translation() = p;
  return T;
}

core::TriangleMesh Subdivided(core::TriangleMesh m, int rounds) {
  for (int round = 0; round < rounds; ++round) {
    core::TriangleMesh out;
    out.source = m.source;
    for (const auto& t : m.triangles) {
      const Eigen::Vector3f a = m.vertices[t[0]], b = m.vertices[t[1]], c = m.vertices[t[2]];
      const Eigen::Vector3f ab = (a + b) / 2, bc = (b + c) / 2, ca = (c + a) / 2;
      for (const auto& tri : {std::array{a, ab, ca}, std::array{ab, b, bc}, std::array{ca, bc, c},
                              std::array{ab, bc, ca}}) {
        const int base = static_cast<int>(out.vertices.size());
        for (const auto& v : tri) out.vertices.push_back(v);
        out.triangles.emplace_back(base, base + 1, base + 2);
      }
    }
    m = std::move(out);
  }
  return m;
}

cv::Mat RenderDepth(const geometry::EmbreeScene& scene, const geometry::PixelRayTable& table,
                    const Eigen::Isometry3d& world_from_camera) {
  std::vector<uint32_t> pixels(table.width() * table.height());
  for (uint32_t i = 0; i < pixels.size(); ++i) pixels[i] = i;
  std::vector<geometry::Ray> rays;
  std::vector<geometry::Hit> hits;
  geometry::CastPixelRays(scene, table, world_from_camera, pixels, &rays, &hits);
  cv::Mat depth(table.height(), table.width(), CV_16UC1, cv::Scalar(0));
  for (size_t i = 0; i < hits.size(); ++i) {
    if (hits[i].valid() && hits[i].t < 13.0f) {
      depth.at<uint16_t>(static_cast<int>(i)) =
          static_cast<uint16_t>(std::lround(hits[i].t * 5000.0));
    }
  }
  return depth;
}

}  // namespace relume::test
