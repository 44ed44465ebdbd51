// The emitter fit's reflectance regions: a room's planes are one region each however finely the
// mesh cuts them (a given mesh's two triangles or a fused mesh's hundreds), and a sphere is not
// one plane.
#include <set>

#include <gtest/gtest.h>

#include "lib/illum/emitter_fit.h"
#include "tests/geometry/scenes.h"

namespace relume::illum {
namespace {

size_t Count(const std::vector<int32_t>& regions) {
  return std::set<int32_t>(regions.begin(), regions.end()).size();
}

TEST(PlanarRegions, APlaneIsOneRegionHoweverFinelyItIsCut) {
  const core::TriangleMesh room = test::FurnishedRoom();
  const auto coarse = PlanarRegions(room, 10, 0.02);
  ASSERT_EQ(coarse.size(), room.triangles.size());
  // Each quad's two triangles are one region: at most half as many regions as triangles.
  EXPECT_LE(Count(coarse), room.triangles.size() / 2);
  const core::TriangleMesh fine = test::Subdivided(room, 2);
  const auto fine_regions = PlanarRegions(fine, 10, 0.02);
  EXPECT_EQ(Count(fine_regions), Count(coarse));
  // The floor and the table top are parallel but 0.75 m apart: two regions.
  const auto up = [&](const core::TriangleMesh& m, size_t t, float z) {
    const auto& f = m.triangles[t];
    return std::abs(m.vertices[f[0]].z() - z) < 1e-4f &&
           std::abs(m.vertices[f[1]].z() - z) < 1e-4f && std::abs(m.vertices[f[2]].z() - z) < 1e-4f;
  };
  std::set<int32_t> floor, table;
  for (size_t t = 0; t < fine.triangles.size(); ++t) {
    const auto& f = fine.triangles[t];
    const float cx =
        (fine.vertices[f[0]].x() + fine.vertices[f[1]].x() + fine.vertices[f[2]].x()) / 3;
    const float cy =
        (fine.vertices[f[0]].y() + fine.vertices[f[1]].y() + fine.vertices[f[2]].y()) / 3;
    if (up(fine, t, 0.0f) && std::abs(cx) > 1.0f && std::abs(cy) < 1.0f)
      floor.insert(fine_regions[t]);
    if (up(fine, t, 0.75f) && std::abs(cx) < 0.5f) table.insert(fine_regions[t]);
  }
  ASSERT_EQ(floor.size(), 1u);
  ASSERT_EQ(table.size(), 1u);
  EXPECT_NE(*floor.begin(), *table.begin());
}

TEST(PlanarRegions, ACurvedSurfaceBecomesPatches) {
  const core::TriangleMesh sphere = geometry::UvSphere({0, 0, 0}, 0.5f, 32);
  const auto regions = PlanarRegions(sphere, 10, 0.02);
  // 10 degrees of a 0.5 m sphere: many patches, each much smaller than the whole.
  EXPECT_GT(Count(regions), 50u);
}

}  // namespace
}  // namespace relume::illum
