#include "lib/geometry/primitive_meshes.h"

#include <cmath>

namespace relume::geometry {

void AddBox(core::TriangleMesh* m, const Eigen::Vector3f& lo, const Eigen::Vector3f& hi) {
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

core::TriangleMesh UvSphere(const Eigen::Vector3f& c, float r, int segments) {
  core::TriangleMesh m;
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

}  // namespace relume::geometry
