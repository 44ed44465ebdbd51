#include "tests/geometry/scenes.h"

#include <cmath>

namespace relume::test {

void AddBox(geometry::TriangleMesh* m, const Eigen::Vector3f& lo, const Eigen::Vector3f& hi) {
  const int b = static_cast<int>(m->vertices.size());
  for (int i = 0; i < 8; ++i) {
    m->vertices.emplace_back(i & 1 ? hi.x() : lo.x(), i & 2 ? hi.y() : lo.y(),
                             i & 4 ? hi.z() : lo.z());
  }
  // Each face as two triangles, counter-clockwise seen from outside.
  const int f[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4},
                       {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
  for (const auto& q : f) {
    m->triangles.emplace_back(b + q[0], b + q[1], b + q[2]);
    m->triangles.emplace_back(b + q[0], b + q[2], b + q[3]);
  }
}

geometry::TriangleMesh FurnishedRoom() {
  geometry::TriangleMesh m;
  m.source = "furnished_room";
  AddBox(&m, {-2.0f, -2.5f, 0.0f}, {2.0f, 2.5f, 2.6f});    // walls, floor, ceiling
  for (auto& t : m.triangles) std::swap(t[1], t[2]);       // face inwards
  AddBox(&m, {-0.6f, -0.4f, 0.0f}, {0.6f, 0.4f, 0.75f});   // table
  AddBox(&m, {1.4f, 1.2f, 0.0f}, {2.0f, 2.3f, 1.8f});      // cabinet against a wall
  AddBox(&m, {-1.8f, -2.2f, 0.0f}, {-1.3f, -1.7f, 0.5f});  // crate in a corner
  AddBox(&m, {-2.0f, 0.5f, 0.9f}, {-1.9f, 1.5f, 1.7f});    // a picture frame
  return m;
}

geometry::TriangleMesh UvSphere(const Eigen::Vector3f& c, float r, int segments) {
  geometry::TriangleMesh m;
  const int rings = segments / 2;
  for (int i = 0; i <= rings; ++i) {
    const double th = M_PI * i / rings;
    for (int j = 0; j < segments; ++j) {
      const double ph = 2 * M_PI * j / segments;
      m.vertices.push_back(c + r * Eigen::Vector3f(static_cast<float>(std::sin(th) * std::cos(ph)),
                                                   static_cast<float>(std::sin(th) * std::sin(ph)),
                                                   static_cast<float>(std::cos(th))));
    }
  }
  for (int i = 0; i < rings; ++i) {
    for (int j = 0; j < segments; ++j) {
      const int a = i * segments + j, b = i * segments + (j + 1) % segments;
      const int c2 = a + segments, d = b + segments;
      if (i > 0) m.triangles.emplace_back(a, c2, b);
      if (i < rings - 1) m.triangles.emplace_back(b, c2, d);
    }
  }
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

}  // namespace relume::test
