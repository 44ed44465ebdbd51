// TSDF fusion (Open3D) on exact synthetic depth of a known room: the fused surface against the
// true one, the memory guard against Open3D's own allocation, and the failures named.
#include <cmath>

#include <gtest/gtest.h>

#include "lib/core/param_error.h"
#include "lib/geometry/depth_outlier_filter.h"
#include "lib/geometry/mesh_distance.h"
#include "lib/geometry/mesh_io.h"
#include "lib/geometry/tsdf_fusion.h"
#include "tests/geometry/scenes.h"

namespace relume::geometry {
namespace {

core::CameraCalibration Calib() {
  core::CameraCalibration c;
  c.intrinsics = {320, 240, 262.5, 262.5, 159.5, 119.5, {}};
  c.depth_scale = 5000;
  return c;
}

// A turn round the room from its middle, tilted down and up.
std::vector<Eigen::Isometry3d> Views() {
  std::vector<Eigen::Isometry3d> v;
  for (int k = 0; k < 12; ++k) {
    v.push_back(test::LookFrom({0.3, -0.2, 1.5}, k * M_PI / 6, k % 2 ? -0.5 : 0.2));
  }
  return v;
}

struct Scan {
  core::TriangleMesh truth = test::FurnishedRoom();
  core::CameraCalibration calib = Calib();
  std::vector<Eigen::Isometry3d> poses = Views();
  std::vector<cv::Mat> depth;
  cv::Mat color{240, 320, CV_8UC3, cv::Scalar(40, 120, 200)};
  Scan() {
    const auto scene = MakeMeshScene(truth);
    const PixelRayTable table(calib.intrinsics);
    for (const auto& T : poses) depth.push_back(test::RenderDepth(*scene, table, T));
  }
};

TEST(TsdfFusion, FusedSurfaceLiesOnTheTrueOneWithinAFractionOfAVoxel) {
  const Scan s;
  TsdfFusionParams p;
  p.voxel_m = 0.02;
  TsdfFusion fusion(p);
  for (size_t k = 0; k < s.poses.size(); ++k) {
    ASSERT_TRUE(fusion.Integrate(s.color, s.depth[k], s.calib, s.poses[k]));
  }
  const core::TriangleMesh mesh = fusion.ExtractMesh();
  ASSERT_GT(mesh.triangles.size(), 1000u);
  ASSERT_EQ(mesh.vertex_colors.size(), mesh.vertices.size());
  // The colour comes back linear: code 200 (red, BGR order) through sRGB.
  EXPECT_NEAR(mesh.vertex_colors[0].x(), core::SrgbDecode(200 / 255.0), 0.01);
  const MeshDistanceStats d = MeshToMeshDistance(mesh, s.truth, 50000);
  // Depth quantised at 0.2 mm; the zero crossing interpolated between 2 cm voxels.
  EXPECT_LT(d.median_m, 0.1 * p.voxel_m) << d.mean_m << " " << d.p90_m;
  EXPECT_GT(d.within_2cm, 0.98);
  // And the room is there: the true surface near the fused one, where the views saw it.
  const MeshDistanceStats back = MeshToMeshDistance(s.truth, mesh, 50000);
  EXPECT_GT(back.within_5cm, 0.6) << "the views see most of the room";
}

TEST(TsdfFusion, MemoryBudgetCountsTheBlocksOpen3dAllocates) {
  const Scan s;
  TsdfFusionParams p;
  p.voxel_m = 0.02;
  TsdfFusion fusion(p);
  BlockSet estimate(p);
  for (size_t k = 0; k < 4; ++k) {
    ASSERT_TRUE(fusion.Integrate(s.color, s.depth[k], s.calib, s.poses[k]));
    estimate.Add(s.depth[k], s.calib, s.poses[k]);
    // The count the guard charges is the volume's own, frame by frame.
    EXPECT_EQ(fusion.blocks(), fusion.volume_blocks()) << "frame " << k;
    EXPECT_EQ(estimate.size(), fusion.volume_blocks()) << "frame " << k;
  }
}

TEST(TsdfFusion, AVoxelSizeOverTheBudgetIsRefusedBeforeAnythingIsAllocated) {
  const Scan s;
  TsdfFusionParams p;
  p.voxel_m = 0.002;
  p.max_memory_mb = 50;
  TsdfFusion fusion(p);
  try {
    fusion.Integrate(s.color, s.depth[0], s.calib, s.poses[0]);
    FAIL() << "no error";
  } catch (const FusionError& e) {
    EXPECT_NE(std::string(e.what()).find("voxel_m=0.002"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("max_memory_mb"), std::string::npos) << e.what();
  }
  EXPECT_EQ(fusion.volume_blocks(), 0u);
  EXPECT_EQ(fusion.frames(), 0u);
  // The same budget takes frames at a voxel size it fits.
  p.voxel_m = 0.05;
  TsdfFusion coarse(p);
  EXPECT_TRUE(coarse.Integrate(s.color, s.depth[0], s.calib, s.poses[0]));
  EXPECT_GT(coarse.volume_blocks(), 0u);
  EXPECT_LE(coarse.MemoryMb(), 50);
  // Without a limit, the machine's available memory is the limit.
  EXPECT_NEAR(TsdfFusion(TsdfFusionParams{}).limit_mb(), AvailableMemoryMb(),
              0.2 * AvailableMemoryMb());
  EXPECT_GT(AvailableMemoryMb(), 0);
}

TEST(TsdfFusion, AFrameOverTheBudgetLeavesWhatWasFused) {
  const Scan s;
  TsdfFusionParams p;
  p.voxel_m = 0.02;
  TsdfFusion probe(p);
  ASSERT_TRUE(probe.Integrate(s.color, s.depth[0], s.calib, s.poses[0]));
  p.max_memory_mb = probe.MemoryMb() * 1.05;  // room for the first frame only
  TsdfFusion fusion(p);
  ASSERT_TRUE(fusion.Integrate(s.color, s.depth[0], s.calib, s.poses[0]));
  const size_t before = fusion.ExtractMesh().triangles.size();
  bool refused = false;
  for (size_t k = 1; k < s.poses.size() && !refused; ++k) {
    try {
      fusion.Integrate(s.color, s.depth[k], s.calib, s.poses[k]);
    } catch (const FusionError&) {
      refused = true;
    }
  }
  ASSERT_TRUE(refused);
  EXPECT_LE(fusion.MemoryMb(), p.max_memory_mb);
  EXPECT_EQ(fusion.blocks(), fusion.volume_blocks());
  EXPECT_GE(fusion.ExtractMesh().triangles.size(), before);
}

TEST(TsdfFusion, NoDepthIsNoFrameAndBadInputIsNamed) {
  const Scan s;
  TsdfFusion fusion({});
  const cv::Mat none(240, 320, CV_16UC1, cv::Scalar(0));
  EXPECT_FALSE(fusion.Integrate(s.color, none, s.calib, s.poses[0]));
  EXPECT_EQ(fusion.frames(), 0u);
  EXPECT_TRUE(fusion.ExtractMesh().triangles.empty());
  Eigen::Isometry3d bad = s.poses[0];
  bad.translation().x() = NAN;
  EXPECT_THROW(fusion.Integrate(s.color, s.depth[0], s.calib, bad), std::invalid_argument);
  EXPECT_THROW(fusion.Integrate(s.color, cv::Mat(10, 10, CV_16UC1), s.calib, s.poses[0]),
               std::invalid_argument);
  TsdfFusionParams p;
  p.voxel_m = 0;
  try {
    TsdfFusion f(p);
    FAIL();
  } catch (const core::ParamError& e) {
    EXPECT_EQ(e.name(), "voxel_m");
  }
}

TEST(DepthOutlierFilter, RemovesFlyingReadingsAndKeepsTheWall) {
  if (!DepthOutlierFilterAvailable()) GTEST_SKIP() << "built without PCL";
  const Scan s;
  cv::Mat depth = s.depth[0].clone();
  const int before = cv::countNonZero(depth);
  // 40 isolated readings half a metre in front of the surface.
  std::vector<cv::Point> flying;
  for (int k = 0; k < 40; ++k) {
    const cv::Point at(20 + 7 * k, 30 + 4 * k);
    depth.at<uint16_t>(at) = static_cast<uint16_t>(depth.at<uint16_t>(at) - 2500);
    flying.push_back(at);
  }
  DepthOutlierParams p;
  p.k = 16;
  p.stride = 1;
  const size_t removed = RemoveDepthOutliers(p, s.calib, &depth);
  for (const auto& at : flying) EXPECT_EQ(depth.at<uint16_t>(at), 0) << at;
  EXPECT_GE(removed, flying.size());
  EXPECT_LT(static_cast<double>(removed), 0.02 * before) << "the surface itself stays";
}

}  // namespace
}  // namespace relume::geometry
