// Frame-to-mesh ICP on synthetic depth of a known mesh, and the TUM trajectory metrics.
#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "lib/geometry/embree_scene.h"
#include "lib/geometry/frame_tracker.h"
#include "lib/geometry/mesh_icp.h"
#include "lib/geometry/pixel_rays.h"
#include "lib/geometry/relocalizer.h"
#include "lib/geometry/surface_sampler.h"
#include "lib/geometry/trajectory_metrics.h"
#include "tests/geometry/scenes.h"

namespace relume::geometry {
namespace {

std::shared_ptr<EmbreeScene> Scene(const core::TriangleMesh& m) {
  auto s = std::make_shared<EmbreeScene>(std::make_shared<const EmbreeDevice>());
  s->AddMesh(m);
  s->Commit();
  return s;
}

Eigen::Isometry3d Perturb(const Eigen::Isometry3d& T, double metres, double degrees,
                          std::mt19937& rng) {
  std::normal_distribution<double> N(0, 1);
  const Eigen::Vector3d axis = Eigen::Vector3d(N(rng), N(rng), N(rng)).normalized();
  const Eigen::Vector3d shift = Eigen::Vector3d(N(rng), N(rng), N(rng)).normalized() * metres;
  Eigen::Isometry3d D = Eigen::Isometry3d::Identity();
  D.linear() = Eigen::AngleAxisd(degrees * M_PI / 180, axis).toRotationMatrix();
  D.translation() = shift;
  Eigen::Isometry3d P = T;
  P.linear() = D.linear() * T.linear();
  P.translation() += D.translation();
  return P;
}

struct PoseError {
  double metres, degrees;
};
PoseError ErrorOf(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  const Eigen::Isometry3d d = a.inverse() * b;
  return {(a.translation() - b.translation()).norm(),
          Eigen::AngleAxisd(d.rotation()).angle() * 180 / M_PI};
}

TEST(MeshIcp, ConvergesFromFiveCentimetresAndThreeDegrees) {
  auto scene = Scene(test::FurnishedRoom());
  PixelRayTable table({640, 480, 525, 525, 319.5, 239.5, {}});
  std::mt19937 rng(11);
  const std::vector<Eigen::Isometry3d> truths = {
      test::LookFrom({0.5, -1.5, 1.5}, 1.2, -0.3), test::LookFrom({-1.0, 1.0, 1.3}, -0.8, -0.2),
      test::LookFrom({1.0, 0.0, 1.6}, 2.6, -0.4), test::LookFrom({0.0, -2.0, 1.2}, 1.9, -0.1)};
  for (size_t k = 0; k < truths.size(); ++k) {
    const cv::Mat depth = test::RenderDepth(*scene, table, truths[k]);
    for (int trial = 0; trial < 3; ++trial) {
      const Eigen::Isometry3d start = Perturb(truths[k], 0.05, 3.0, rng);
      const IcpResult r = AlignDepthToMesh(*scene, table, depth, 5000, start, IcpParams{});
      const PoseError e = ErrorOf(r.world_from_camera, truths[k]);
      EXPECT_TRUE(r.ok) << "view " << k << " inliers " << r.inlier_ratio << " rms " << r.rms_m;
      EXPECT_LT(e.metres, 0.002) << "view " << k << " trial " << trial;
      EXPECT_LT(e.degrees, 0.1) << "view " << k << " trial " << trial;
    }
  }
}

TEST(Relocalizer, FindsTheCameraAnywhereInTheRoomAndIcpFinishesTheJob) {
  // No starting guess at all: the global search proposes, ICP refines; the best result that
  // passes the loss test must be the true pose.
  auto scene = Scene(test::FurnishedRoom());
  const core::CameraIntrinsics K{640, 480, 525, 525, 319.5, 239.5, {}};
  PixelRayTable table(K);
  const Relocalizer reloc(*scene, K);
  EXPECT_GT(reloc.poses(), 1000u);
  const std::vector<Eigen::Isometry3d> truths = {test::LookFrom({0.5, -1.5, 1.5}, 1.2, -0.3),
                                                 test::LookFrom({-1.0, 1.0, 1.3}, -0.8, -0.2),
                                                 test::LookFrom({1.2, 0.3, 1.0}, 2.9, 0.1)};
  for (size_t k = 0; k < truths.size(); ++k) {
    const cv::Mat depth = test::RenderDepth(*scene, table, truths[k]);
    const auto candidates = reloc.Search(depth, 5000);
    ASSERT_FALSE(candidates.empty());
    std::optional<IcpResult> best;
    for (const auto& c : candidates) {
      const IcpResult r =
          AlignDepthToMesh(*scene, table, depth, 5000, c.world_from_camera, IcpParams{});
      if (r.ok && (!best || r.inlier_ratio > best->inlier_ratio)) best = r;
    }
    ASSERT_TRUE(best) << "view " << k << ": no candidate converged";
    const PoseError e = ErrorOf(best->world_from_camera, truths[k]);
    EXPECT_LT(e.metres, 0.005) << "view " << k;
    EXPECT_LT(e.degrees, 0.3) << "view " << k;
  }
}

TEST(MeshIcp, ConvergesFarFromTheWorldOrigin) {
  // The same room moved 10 km away: the twist about the camera centre keeps it conditioned.
  core::TriangleMesh room = test::FurnishedRoom();
  const Eigen::Vector3f offset(1e4f, -5e3f, 0);
  for (auto& v : room.vertices) v += offset;
  auto scene = Scene(room);
  PixelRayTable table({320, 240, 262.5, 262.5, 159.5, 119.5, {}});
  Eigen::Isometry3d truth =
      test::LookFrom(Eigen::Vector3d(0.5, -1.5, 1.5) + offset.cast<double>(), 1.2, -0.3);
  const cv::Mat depth = test::RenderDepth(*scene, table, truth);
  std::mt19937 rng(2);
  IcpParams p;
  p.levels = {{16, 12, 0.3}, {8, 10, 0.1}, {4, 8, 0.04}, {2, 8, 0.02}};
  const IcpResult r = AlignDepthToMesh(*scene, table, depth, 5000, Perturb(truth, 0.05, 3, rng), p);
  const PoseError e = ErrorOf(r.world_from_camera, truth);
  EXPECT_LT(e.metres, 0.005);  // float vertices at 1e4 m carry ~1 mm of rounding
  EXPECT_LT(e.degrees, 0.1);
}

TEST(MeshIcp, ReportsLossWhenTheDepthShowsAnotherScene) {
  auto scene = Scene(test::FurnishedRoom());
  // Another scene: a domed cave (the inside of a sphere) with a few rocks; no flat walls.
  core::TriangleMesh other = test::UvSphere({0.5f, -1.0f, 1.5f}, 2.2f, 64);
  for (auto& t : other.triangles) std::swap(t[1], t[2]);
  test::AddBox(&other, {0.9f, -0.2f, 0.8f}, {1.3f, 0.3f, 1.6f});
  test::AddBox(&other, {1.2f, 0.4f, 1.9f}, {1.6f, 0.7f, 2.3f});
  auto other_scene = Scene(other);
  PixelRayTable table({640, 480, 525, 525, 319.5, 239.5, {}});
  const Eigen::Isometry3d T = test::LookFrom({0.5, -1.0, 1.5}, 1.2, -0.3);
  const cv::Mat depth = test::RenderDepth(*other_scene, table, T);
  const IcpResult r = AlignDepthToMesh(*scene, table, depth, 5000, T, IcpParams{});
  EXPECT_FALSE(r.ok) << "inliers " << r.inlier_ratio << " rms " << r.rms_m;
}

// A guess whose ICP ends beyond max_correction is no pose, and must not displace the result of
// another guess: here every prior lies 5 cm off (ICP from it converges, but moved too far), and
// the last good pose leads ICP to the truth each frame.
TEST(FrameTracker, AGuessThatMovedTooFarNeverDisplacesAGoodResult) {
  auto scene = Scene(test::FurnishedRoom());
  const core::CameraIntrinsics K{320, 240, 262.5, 262.5, 159.5, 119.5, {}};
  PixelRayTable table(K);
  FrameTrackerParams p;
  p.prior_every = true;
  p.max_correction_m = 0.02;
  FrameTracker tracker(*scene, p);
  std::mt19937 rng(5);
  int lost = 0;
  for (int i = 0; i < 12; ++i) {
    const Eigen::Isometry3d truth =
        test::LookFrom({0.3 + 0.005 * i, -1.4, 1.5}, 1.2 + 0.004 * i, -0.3);
    const cv::Mat depth = test::RenderDepth(*scene, table, truth);
    const Eigen::Isometry3d prior = i == 0 ? truth : Perturb(truth, 0.05, 0.0, rng);
    const TrackResult r = tracker.Track(depth, 5000, K, prior);
    if (r.state != TrackState::kOk) {
      ++lost;
      continue;
    }
    const PoseError e = ErrorOf(r.world_from_camera, truth);
    EXPECT_LT(e.metres, 0.002) << "frame " << i;
  }
  EXPECT_EQ(lost, 0);
}

// Refining a prior that is off by a constant 2 cm and 1 degree (a SLAM map's offset): frame 6's
// depth was taken 8 cm to the side of where its pose says (a misassociated frame), and ICP
// follows it. Its correction then jumps by 8 cm: refused, the frame keeps its prior with the
// correction carried from frame 5, which is the truth. With the change bound opened to 1 m,
// frame 6 reads the glitch.
TEST(FrameTracker, RefineRefusesACorrectionThatJumpsAndCarriesTheLastOne) {
  auto scene = Scene(test::FurnishedRoom());
  const core::CameraIntrinsics K{320, 240, 262.5, 262.5, 159.5, 119.5, {}};
  PixelRayTable table(K);
  const Eigen::Isometry3d offset =
      Eigen::Translation3d(0.015, -0.01, 0.008) *
      Eigen::AngleAxisd(M_PI / 180, Eigen::Vector3d(1, 2, 3).normalized());
  for (const double change_m : {0.05, 1.0}) {
    FrameTrackerParams p;
    p.refine_prior = true;
    p.max_correction_change_m = change_m;
    p.max_correction_change_deg = change_m > 0.5 ? 30 : 3;
    FrameTracker tracker(*scene, p);
    for (int i = 0; i < 10; ++i) {
      const Eigen::Isometry3d truth =
          test::LookFrom({0.3 + 0.02 * i, -1.4, 1.5}, 1.2 + 0.0175 * i, -0.3);
      const Eigen::Isometry3d seen = i == 6 ? truth * Eigen::Translation3d(0.08, 0, 0) : truth;
      const TrackResult r =
          tracker.Track(test::RenderDepth(*scene, table, seen), 5000, K, offset * truth);
      ASSERT_EQ(r.state, TrackState::kOk) << "frame " << i;
      const PoseError e = ErrorOf(r.world_from_camera, truth);
      if (i == 6 && change_m > 0.5) {
        EXPECT_GT(e.metres, 0.05) << "the glitch is taken";
        continue;
      }
      EXPECT_LT(e.metres, 0.002) << "frame " << i << ", bound " << change_m;
      EXPECT_LT(e.degrees, 0.1) << "frame " << i << ", bound " << change_m;
      EXPECT_EQ(r.refined, i != 6) << "frame " << i << ", bound " << change_m;
    }
    EXPECT_EQ(tracker.counts().jumps, change_m > 0.5 ? 0u : 1u);
  }
}

// A prior that jumps 10 cm at frame 4 and stays there (a SLAM loop closure): frames 4 and 5 jump
// to the same new correction and are refused, carried with the old one; the third confirms it,
// and from frame 6 on the poses are right again.
TEST(FrameTracker, RefineFollowsAPriorThatJumpedOnceThreeFramesAgree) {
  auto scene = Scene(test::FurnishedRoom());
  const core::CameraIntrinsics K{320, 240, 262.5, 262.5, 159.5, 119.5, {}};
  PixelRayTable table(K);
  FrameTrackerParams p;
  p.refine_prior = true;
  FrameTracker tracker(*scene, p);
  const Eigen::Isometry3d before(Eigen::Translation3d(0.01, 0, 0));
  const Eigen::Isometry3d after(Eigen::Translation3d(0.01, 0.1, 0.02));
  for (int i = 0; i < 10; ++i) {
    const Eigen::Isometry3d truth =
        test::LookFrom({0.3 + 0.02 * i, -1.4, 1.5}, 1.2 + 0.0175 * i, -0.3);
    const TrackResult r = tracker.Track(test::RenderDepth(*scene, table, truth), 5000, K,
                                        (i < 4 ? before : after) * truth);
    const PoseError e = ErrorOf(r.world_from_camera, truth);
    if (i == 4 || i == 5) {
      EXPECT_FALSE(r.refined) << "frame " << i;
      EXPECT_GT(e.metres, 0.05) << "frame " << i << " carries the old correction";
      continue;
    }
    EXPECT_TRUE(r.refined) << "frame " << i;
    EXPECT_LT(e.metres, 0.002) << "frame " << i;
  }
  EXPECT_EQ(tracker.counts().jumps, 2u);
}

TEST(MeshIcp, BadInputsAreRejected) {
  auto scene = Scene(test::FurnishedRoom());
  PixelRayTable table({64, 48, 50, 50, 31.5, 23.5, {}});
  EXPECT_THROW(AlignDepthToMesh(*scene, table, cv::Mat(10, 10, CV_16UC1), 5000,
                                Eigen::Isometry3d::Identity(), IcpParams{}),
               std::invalid_argument);
  Eigen::Isometry3d nan_pose = Eigen::Isometry3d::Identity();
  nan_pose.translation().x() = NAN;
  EXPECT_THROW(AlignDepthToMesh(*scene, table, cv::Mat(48, 64, CV_16UC1, cv::Scalar(0)), 5000,
                                nan_pose, IcpParams{}),
               std::invalid_argument);
  // No depth at all: not ok, no crash.
  const IcpResult r = AlignDepthToMesh(*scene, table, cv::Mat(48, 64, CV_16UC1, cv::Scalar(0)),
                                       5000, Eigen::Isometry3d::Identity(), IcpParams{});
  EXPECT_FALSE(r.ok);
}

std::vector<io::StampedPose> Circle(int n, double seconds) {
  std::vector<io::StampedPose> v;
  for (int i = 0; i < n; ++i) {
    const double t = seconds * i / (n - 1);
    io::StampedPose p;
    p.stamp_ns = static_cast<int64_t>(t * 1e9);
    p.world_from_camera = test::LookFrom({std::cos(t), std::sin(t), 1.0 + 0.1 * t}, t + 1.5, -0.2);
    v.push_back(p);
  }
  return v;
}

TEST(TrajectoryMetrics, RigidlyMovedCopyHasZeroErrorAndItsTransformIsRecovered) {
  auto gt = Circle(61, 6.0);
  Eigen::Isometry3d M = Eigen::Isometry3d::Identity();
  M.linear() = Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  M.translation() = Eigen::Vector3d(5, -2, 1);
  auto est = gt;
  for (auto& p : est) p.world_from_camera = M * p.world_from_camera;
  TrajectoryMetrics m = EvaluateTrajectory(est, gt);
  EXPECT_EQ(m.matched, 61u);
  EXPECT_LT(m.ate_rmse_m, 1e-9);
  EXPECT_LT(m.rpe_trans_rmse_m_per_s, 1e-9);
  EXPECT_LT(m.rpe_rot_rmse_deg_per_s, 1e-7);
  EXPECT_TRUE(m.gt_from_estimate.isApprox(M.inverse(), 1e-9));
}

TEST(TrajectoryMetrics, KnownNoiseAndDriftAreMeasured) {
  auto gt = Circle(101, 10.0);
  auto est = gt;
  // Alternating +-1 cm along x: ATE RMSE is 1 cm (the alignment cannot absorb it).
  for (size_t i = 0; i < est.size(); ++i) {
    est[i].world_from_camera.translation().x() += (i % 2 ? 0.01 : -0.01);
  }
  TrajectoryMetrics m = EvaluateTrajectory(est, gt);
  EXPECT_NEAR(m.ate_rmse_m, 0.01, 5e-4);
  // A drift of 2 cm per second on a straight, non-rotating path: RPE over 1 s is 2 cm/s.
  gt.clear();
  for (int i = 0; i < 101; ++i) {
    io::StampedPose p;
    p.stamp_ns = static_cast<int64_t>(i) * 100000000LL;
    p.world_from_camera = test::LookFrom({0.05 * i, 0.0, 1.0}, 0.3, -0.1);
    gt.push_back(p);
  }
  est = gt;
  Eigen::Isometry3d step = Eigen::Isometry3d::Identity();
  step.translation() = Eigen::Vector3d(0.002, 0, 0);  // per 0.1 s frame
  for (size_t i = 1; i < est.size(); ++i) {
    const Eigen::Isometry3d rel = gt[i - 1].world_from_camera.inverse() * gt[i].world_from_camera;
    est[i].world_from_camera = est[i - 1].world_from_camera * rel * step;
  }
  m = EvaluateTrajectory(est, gt, 0.02, 1.0);
  EXPECT_NEAR(m.rpe_trans_rmse_m_per_s, 0.02, 1e-6);
  EXPECT_EQ(m.rpe_pairs, 91u);
}

}  // namespace
}  // namespace relume::geometry

// The pose_tracker and raycaster nodes in a graph, on a sequence written to disk.
#include <filesystem>
#include <fstream>
#include <map>

#include <opencv2/imgcodecs.hpp>

#include "lib/geometry/mesh_io.h"
#include "lib/graph/executor.h"
#include "lib/graph/graph.h"
#include "lib/graph/launch_file.h"
#include "lib/io/calibration_io.h"
#include "lib/io/rgbd_dataset.h"
#include "msgs/surface_samples.h"
#include "tests/graph/test_nodes.h"

namespace relume::geometry {
namespace {

namespace fs = std::filesystem;

// Ten frames moving 2 cm and 1 degree each through the furnished room; frames 5 and 6 see a cave
// instead of the room. Returns the true poses.
// With cut, frames 5 to 9 jump to the other side of the room instead (and see the room).
// With depth_camera, the depth is that camera's, and the calibration says so. With
// depth_delay_frames, each depth image is taken that share of a frame after its colour image, and
// depth.txt stamps it so.
std::vector<Eigen::Isometry3d> WriteSequence(const fs::path& root, bool cut = false,
                                             const core::DepthCamera* depth_camera = nullptr,
                                             double depth_delay_frames = 0) {
  fs::remove_all(root);
  fs::create_directories(root / "rgb");
  fs::create_directories(root / "depth");
  fs::create_directories(root / "calib");
  fs::create_directories(root / "mesh");
  const core::TriangleMesh room = test::FurnishedRoom();
  SaveMeshPly(room, (root / "mesh" / "scene.ply").string());
  core::CameraCalibration calib;
  calib.intrinsics = {320, 240, 262.5, 262.5, 159.5, 119.5, {}};
  if (depth_camera) calib.depth_camera = *depth_camera;
  io::SaveCalibration(calib, (root / "calib" / "camera.yaml").string());
  auto scene = Scene(room);
  core::TriangleMesh cave = test::UvSphere({0.0f, -1.0f, 1.4f}, 2.0f, 48);
  for (auto& t : cave.triangles) std::swap(t[1], t[2]);
  auto cave_scene = Scene(cave);
  PixelRayTable table(depth_camera ? depth_camera->intrinsics : calib.intrinsics);
  const Eigen::Isometry3d color_from_depth =
      depth_camera ? depth_camera->color_from_depth : Eigen::Isometry3d::Identity();
  std::ofstream rgb(root / "rgb.txt"), depth(root / "depth.txt"), gt(root / "groundtruth.txt");
  std::vector<Eigen::Isometry3d> truth;
  auto pose_at = [cut](double i) {
    return cut && i >= 5 ? test::LookFrom({-1.0 + 0.02 * i, 1.0, 1.3}, -0.8 + 0.0175 * i, -0.2)
                         : test::LookFrom({0.3 + 0.02 * i, -1.4, 1.5}, 1.2 + 0.0175 * i, -0.3);
  };
  for (int i = 0; i < 10; ++i) {
    // 2 cm and 1 degree per frame; frames 5 and 6 see the cave instead of the room.
    const Eigen::Isometry3d T = pose_at(i);
    truth.push_back(T);
    const std::string stamp = io::FormatStamp(1000000000LL + i * 33333333LL);
    const std::string depth_stamp = io::FormatStamp(1000000000LL + i * 33333333LL +
                                                    std::llround(depth_delay_frames * 33333333.0));
    cv::imwrite((root / "rgb" / (stamp + ".png")).string(),
                cv::Mat(240, 320, CV_8UC3, cv::Scalar(50, 60, 70)));
    cv::imwrite((root / "depth" / (depth_stamp + ".png")).string(),
                test::RenderDepth(!cut && (i == 5 || i == 6) ? *cave_scene : *scene, table,
                                  pose_at(i + depth_delay_frames) * color_from_depth));
    rgb << stamp << " rgb/" << stamp << ".png\n";
    depth << depth_stamp << " depth/" << depth_stamp << ".png\n";
    gt << io::FormatTumPose(1000000000LL + i * 33333333LL, T) << "\n";
  }
  return truth;
}

TEST(PoseTrackerNode, TracksReportsLossAndReacquires) {
  const fs::path root = fs::temp_directory_path() / "relume_tracker_seq";
  const std::vector<Eigen::Isometry3d> truth = WriteSequence(root);
  const std::string launch = std::string(RELUME_SOURCE_DIR) + "/launch/track.yaml";
  const fs::path out = root / "out";
  graph::RunResult r = graph::RunGraph(graph::BuildGraph(
      graph::LoadLaunchFile(launch, {{"dataset", root.string()}, {"out", out.string()}})));
  ASSERT_TRUE(r.ok) << r.error;
  auto est = io::ReadTumTrajectory((out / "trajectory.txt").string());
  std::vector<int> tracked;
  for (const auto& p : est) {
    const int i = static_cast<int>(std::lround((p.stamp_ns - 1000000000LL) / 33333333.0));
    tracked.push_back(i);
    const PoseError e = ErrorOf(p.world_from_camera, truth[i]);
    EXPECT_LT(e.metres, 0.002) << "frame " << i;
    EXPECT_LT(e.degrees, 0.1) << "frame " << i;
  }
  EXPECT_EQ(tracked, (std::vector<int>{0, 1, 2, 3, 4, 7, 8, 9}))
      << "lost 5 and 6, re-acquired at 7";
}

TEST(PoseTrackerNode, RelocalizesAfterACutWithoutAPrior) {
  const fs::path root = fs::temp_directory_path() / "relume_tracker_cut";
  const std::vector<Eigen::Isometry3d> truth = WriteSequence(root, true);
  const std::string launch = std::string(RELUME_SOURCE_DIR) + "/launch/track.yaml";
  for (const bool relocalize : {false, true}) {
    const fs::path out = root / (relocalize ? "with" : "without");
    graph::RunResult r = graph::RunGraph(graph::BuildGraph(
        graph::LoadLaunchFile(launch, {{"dataset", root.string()},
                                       {"out", out.string()},
                                       {"relocalize", relocalize ? "true" : "false"}})));
    ASSERT_TRUE(r.ok) << r.error;
    std::vector<int> tracked;
    for (const auto& p : io::ReadTumTrajectory((out / "trajectory.txt").string())) {
      const int i = static_cast<int>(std::lround((p.stamp_ns - 1000000000LL) / 33333333.0));
      tracked.push_back(i);
      const PoseError e = ErrorOf(p.world_from_camera, truth[i]);
      EXPECT_LT(e.metres, 0.005) << "frame " << i << (relocalize ? " with" : " without");
    }
    if (relocalize) {
      EXPECT_EQ(tracked, (std::vector<int>{0, 1, 2, 3, 4, 5, 6, 7, 8, 9}))
          << "the search finds the camera on the first frame after the cut";
    } else {
      EXPECT_EQ(tracked, (std::vector<int>{0, 1, 2, 3, 4})) << "lost from the cut on";
    }
  }
}

// A SLAM pose that drifts (3 mm and 0.3 degrees more each frame, in a fixed direction): refined
// against the mesh it is the true pose again, except where the depth cannot fix it (frames 5
// and 6 see a cave), which keep the prior with the last correction found (frame 4's).
TEST(PoseTrackerNode, RefinesADriftingPriorAndKeepsItWhereTheDepthCannotFixIt) {
  const fs::path root = fs::temp_directory_path() / "relume_tracker_refine";
  const std::vector<Eigen::Isometry3d> truth = WriteSequence(root);
  std::vector<Eigen::Isometry3d> prior;
  {
    std::ofstream gt(root / "groundtruth.txt");
    for (size_t i = 0; i < truth.size(); ++i) {
      Eigen::Isometry3d P = truth[i];
      P.linear() = Eigen::AngleAxisd(0.3 * i * M_PI / 180, Eigen::Vector3d(1, 2, 3).normalized())
                       .toRotationMatrix() *
                   P.linear();
      P.translation() += 0.003 * i * Eigen::Vector3d(2, -1, 1).normalized();
      prior.push_back(P);
      gt << io::FormatTumPose(1000000000LL + i * 33333333LL, P) << "\n";
    }
  }
  const std::string launch = std::string(RELUME_SOURCE_DIR) + "/launch/track.yaml";
  const fs::path out = root / "out";
  graph::RunResult r = graph::RunGraph(graph::BuildGraph(graph::LoadLaunchFile(
      launch, {{"dataset", root.string()}, {"out", out.string()}, {"prior", "refine"}})));
  ASSERT_TRUE(r.ok) << r.error;
  const auto est = io::ReadTumTrajectory((out / "trajectory.txt").string());
  ASSERT_EQ(est.size(), truth.size()) << "every frame has a pose";
  for (const auto& p : est) {
    const int i = static_cast<int>(std::lround((p.stamp_ns - 1000000000LL) / 33333333.0));
    const PoseError drift = ErrorOf(prior[i], truth[i]);
    const PoseError e = ErrorOf(p.world_from_camera, truth[i]);
    if (i == 5 || i == 6) {
      // The cave: frame 4's correction, carried, leaves what the prior drifted since.
      const PoseError since = ErrorOf(prior[4].inverse() * prior[i], truth[4].inverse() * truth[i]);
      EXPECT_LT(e.metres, drift.metres / 2) << "frame " << i;
      EXPECT_NEAR(e.degrees, since.degrees, 0.05) << "frame " << i;
      continue;
    }
    EXPECT_LT(e.metres, 0.002) << "frame " << i << ", drifted " << drift.metres << " m";
    EXPECT_LT(e.degrees, 0.1) << "frame " << i << ", drifted " << drift.degrees << " deg";
  }
  EXPECT_GT(ErrorOf(prior[9], truth[9]).degrees, 2.5);
}

// Runs launch/track.yaml on root with the given prior mode into root/out_name, and returns each
// frame's pose error against truth, by frame.
std::map<int, PoseError> TrackedErrors(const fs::path& root, const std::string& out_name,
                                       const std::vector<Eigen::Isometry3d>& truth,
                                       const std::string& prior) {
  const fs::path out = root / out_name;
  graph::RunResult r = graph::RunGraph(graph::BuildGraph(graph::LoadLaunchFile(
      std::string(RELUME_SOURCE_DIR) + "/launch/track.yaml",
      {{"dataset", root.string()}, {"out", out.string()}, {"prior", prior}})));
  EXPECT_TRUE(r.ok) << r.error;
  std::map<int, PoseError> errors;
  if (!r.ok) return errors;
  for (const auto& p : io::ReadTumTrajectory((out / "trajectory.txt").string())) {
    const int i = static_cast<int>(std::lround((p.stamp_ns - 1000000000LL) / 33333333.0));
    errors[i] = ErrorOf(p.world_from_camera, truth[i]);
  }
  return errors;
}

// A rig whose depth camera sits 25 mm beside the colour camera and turned 1 degree, with its own
// focal length, as a Kinect's does: told so by the calibration, the refined pose is the colour
// camera's. Told nothing, ICP finds the depth camera's pose, and the colour rays are 25 mm off.
TEST(PoseTrackerNode, RefinesTheColourCamerasPoseWhenTheCalibrationPlacesTheDepthCamera) {
  core::DepthCamera depth;
  depth.intrinsics = {320, 240, 290, 291, 161.5, 118.5, {}};
  depth.color_from_depth = Eigen::Translation3d(0.025, 0.002, -0.001) *
                           Eigen::AngleAxisd(M_PI / 180, Eigen::Vector3d::UnitY());
  const fs::path root = fs::temp_directory_path() / "relume_tracker_rig";
  const std::vector<Eigen::Isometry3d> truth = WriteSequence(root, false, &depth);
  {
    // A prior 1 cm and half a degree off, each frame another way.
    std::mt19937 rng(11);
    std::ofstream gt(root / "groundtruth.txt");
    for (size_t i = 0; i < truth.size(); ++i) {
      gt << io::FormatTumPose(1000000000LL + i * 33333333LL, Perturb(truth[i], 0.01, 0.5, rng))
         << "\n";
    }
  }
  for (const bool told : {true, false}) {
    if (!told) {
      core::CameraCalibration c = io::LoadCalibration((root / "calib" / "camera.yaml").string());
      ASSERT_TRUE(c.depth_camera);
      c.depth_camera.reset();
      io::SaveCalibration(c, (root / "calib" / "camera.yaml").string());
    }
    double worst_m = 0;
    int frames = 0;
    for (const auto& [i, e] : TrackedErrors(root, told ? "told" : "untold", truth, "refine")) {
      if (i == 5 || i == 6) continue;  // the cave: the prior is kept
      worst_m = std::max(worst_m, e.metres);
      ++frames;
      if (told) {
        EXPECT_LT(e.metres, 0.002) << "frame " << i;
        EXPECT_LT(e.degrees, 0.1) << "frame " << i;
      }
    }
    EXPECT_EQ(frames, 8);
    if (!told) {
      EXPECT_GT(worst_m, 0.015) << "the untold rig is refined to its depth camera";
    }
  }
}

// A camera whose depth comes 15 ms (0.45 of a frame: 9 mm and 0.45 degrees of motion) after its
// colour, as an unsynchronised RGB-D sensor's does, and says so in its stamps, with a prior that
// drifts 1 mm and 0.1 degrees a frame: the refined pose is the colour camera's at the colour's
// instant, from the second frame on (two priors give the camera's velocity). With the depth's
// stamps taken for the colour's, ICP finds where the camera was when it took the depth.
TEST(PoseTrackerNode, ADepthTakenAfterItsColourIsTrackedAtTheColoursInstant) {
  const fs::path root = fs::temp_directory_path() / "relume_tracker_delay";
  const std::vector<Eigen::Isometry3d> truth = WriteSequence(root, false, nullptr, 0.45);
  {
    std::ofstream gt(root / "groundtruth.txt");
    for (size_t i = 0; i < truth.size(); ++i) {
      Eigen::Isometry3d P = truth[i];
      P.linear() = Eigen::AngleAxisd(0.1 * i * M_PI / 180, Eigen::Vector3d(1, 2, 3).normalized())
                       .toRotationMatrix() *
                   P.linear();
      P.translation() += 0.001 * i * Eigen::Vector3d(2, -1, 1).normalized();
      gt << io::FormatTumPose(1000000000LL + i * 33333333LL, P) << "\n";
    }
  }
  for (const bool stamped : {true, false}) {
    if (!stamped) {
      // The same images, each listed at its colour's stamp.
      const io::RgbdDataset d = io::OpenRgbdDataset(root.string());
      std::ofstream depth(root / "depth.txt");
      for (const auto& f : d.frames)
        depth << io::FormatStamp(f.stamp_ns) << " " << f.depth_path << "\n";
    }
    double worst_m = 0;
    int frames = 0;
    for (const auto& [i, e] :
         TrackedErrors(root, stamped ? "stamped" : "unstamped", truth, "refine")) {
      // 0 comes before there is a velocity; the cave (5, 6) keeps its prior.
      if (i == 0 || i == 5 || i == 6) continue;
      worst_m = std::max(worst_m, e.metres);
      ++frames;
      if (stamped) {
        EXPECT_LT(e.metres, 0.002) << "frame " << i;
        EXPECT_LT(e.degrees, 0.1) << "frame " << i;
      }
    }
    EXPECT_EQ(frames, 7);
    if (!stamped) {
      EXPECT_GT(worst_m, 0.006) << "tracked at the depth's instant";
    }
  }
}

// Tracking alone (seeded by the first prior), the velocity is ICP's own: each frame from the
// third of a run on is at its colour's instant. The cave loses 5 and 6; 7 and 8, re-acquired,
// have no velocity yet.
TEST(PoseTrackerNode, TrackingADelayedDepthTakesTheVelocityFromItsOwnPoses) {
  const fs::path root = fs::temp_directory_path() / "relume_tracker_delay_first";
  const std::vector<Eigen::Isometry3d> truth = WriteSequence(root, false, nullptr, 0.45);
  std::vector<int> checked;
  for (const auto& [i, e] : TrackedErrors(root, "out", truth, "first")) {
    if (i == 2 || i == 3 || i == 4 || i == 9) {
      checked.push_back(i);
      EXPECT_LT(e.metres, 0.002) << "frame " << i;
      EXPECT_LT(e.degrees, 0.1) << "frame " << i;
    } else {
      EXPECT_GT(e.metres, 0.006) << "frame " << i << " has no velocity: at the depth's instant";
    }
  }
  EXPECT_EQ(checked, (std::vector<int>{2, 3, 4, 9}));
}

// Brute force, for the raycaster test: the nearest hit of a ray over every triangle
// (Moeller-Trumbore, double).
bool NearestHit(const core::TriangleMesh& mesh, const Eigen::Vector3d& o, const Eigen::Vector3d& d,
                double* t_hit, Eigen::Vector3d* n_hit) {
  double best = INFINITY;
  for (const auto& tri : mesh.triangles) {
    const Eigen::Vector3d a = mesh.vertices[tri[0]].cast<double>();
    const Eigen::Vector3d e1 = mesh.vertices[tri[1]].cast<double>() - a;
    const Eigen::Vector3d e2 = mesh.vertices[tri[2]].cast<double>() - a;
    const Eigen::Vector3d p = d.cross(e2);
    const double det = e1.dot(p);
    if (std::abs(det) < 1e-12) continue;
    const Eigen::Vector3d s = o - a;
    const double u = s.dot(p) / det;
    if (u < 0 || u > 1) continue;
    const Eigen::Vector3d q = s.cross(e1);
    const double v = d.dot(q) / det;
    if (v < 0 || u + v > 1) continue;
    const double t = e2.dot(q) / det;
    if (t > 1e-4 && t < best) {
      best = t;
      *n_hit = e1.cross(e2).normalized();
    }
  }
  *t_hit = best;
  return std::isfinite(best);
}

// WriteSequence's frames at root, ray-cast by a raycaster node whose params add `params` (", key:
// value" pairs) to its mesh, as a sink kept them: one SurfaceSamples a frame.
std::vector<std::shared_ptr<const msgs::SurfaceSamples>> RaycastSequence(
    const fs::path& root, const std::string& params) {
  const fs::path launch = root / "raycast_to_sink.yaml";
  std::ofstream(launch) << "mode: lockstep\n"
                           "nodes:\n"
                           "  - {type: dataset_replay, name: replay, params: {path: "
                        << root.string()
                        << "}}\n"
                           "  - {type: raycaster, name: raycaster, params: {mesh: "
                        << (root / "mesh" / "scene.ply").string() << params
                        << "}}\n"
                           "  - {type: test_samples_sink, name: sink, remap: {in: samples}}\n";
  test::TestLog::Get().Clear();
  graph::RunResult r = graph::RunGraph(graph::BuildGraph(graph::LoadLaunchFile(launch.string())));
  EXPECT_TRUE(r.ok) << r.error;
  std::vector<std::shared_ptr<const msgs::SurfaceSamples>> out;
  for (const auto& m : test::TestLog::Get().Kept("sink")) {
    out.push_back(std::static_pointer_cast<const msgs::SurfaceSamples>(m));
  }
  test::TestLog::Get().Clear();
  return out;
}

TEST(RaycasterNode, SamplesLieOnTheMeshAtTheirPixelsAndDepthMismatchesAreRejected) {
  const fs::path root = fs::temp_directory_path() / "relume_raycaster_seq";
  const std::vector<Eigen::Isometry3d> truth = WriteSequence(root);
  const auto kept = RaycastSequence(root, "");
  ASSERT_EQ(kept.size(), 10u);
  const core::TriangleMesh room = test::FurnishedRoom();
  const double fx = 262.5, fy = 262.5, cx = 159.5, cy = 119.5;
  for (size_t k = 0; k < kept.size(); ++k) {
    const auto& msg = *kept[k];
    const core::SurfaceSampleSet& s = msg.samples;
    ASSERT_EQ(msg.header.stamp_ns, 1000000000LL + static_cast<int64_t>(k) * 33333333LL);
    ASSERT_EQ(s.size(), 320u * 240u);
    const core::SampleCounts& c = s.counts;
    EXPECT_EQ(c.used + c.no_hit + c.depth_mismatch + c.depth_edge + c.saturation_edge + c.grazing +
                  c.invalid,
              c.pixels);
    const uint32_t hits = c.pixels - c.no_hit;
    if (k == 5 || k == 6) {
      // Their depth images were rendered from another room: the mesh disagrees nearly everywhere.
      EXPECT_GT(c.depth_mismatch, 0.9 * hits) << "frame " << k;
      continue;
    }
    EXPECT_EQ(c.depth_mismatch, 0u) << "frame " << k;
    EXPECT_GT(c.used, 0.9 * hits) << "frame " << k;
    const Eigen::Isometry3d camera_from_world = truth[k].inverse();
    int checked = 0;
    for (size_t i = 0; i < s.size(); i += 97) {
      if (s.flags[i] & core::kSampleRejectMask) continue;
      const double u = s.pixel_index[i] % 320, v = s.pixel_index[i] / 320;
      // At its own pixel: reprojected through the calibration, independently of the ray table.
      const Eigen::Vector3d p = camera_from_world * s.position_world[i].cast<double>();
      ASSERT_GT(p.z(), 0);
      EXPECT_NEAR(fx * p.x() / p.z() + cx, u, 1e-2) << "frame " << k << " sample " << i;
      EXPECT_NEAR(fy * p.y() / p.z() + cy, v, 1e-2) << "frame " << k << " sample " << i;
      // On the mesh, at the first hit along that pixel's ray, with the hit face's normal
      // turned towards the camera.
      const Eigen::Vector3d o = truth[k].translation();
      const Eigen::Vector3d d =
          (truth[k].rotation() * Eigen::Vector3d((u - cx) / fx, (v - cy) / fy, 1)).normalized();
      double t = 0;
      Eigen::Vector3d n = Eigen::Vector3d::Zero();
      ASSERT_TRUE(NearestHit(room, o, d, &t, &n));
      EXPECT_LT((o + t * d - s.position_world[i].cast<double>()).norm(), 1e-4)
          << "frame " << k << " sample " << i;
      if (n.dot(d) > 0) n = -n;
      EXPECT_GT(n.dot(s.normal_world[i].cast<double>()), 0.9999);
      ++checked;
    }
    EXPECT_GT(checked, 500) << "frame " << k;
  }
}

// With the colour camera's exposure time given, each sample after the first frame counts
// 1 / (1 + (blur / 2 px)^2), at least 0.05, its blur the distance from its pixel to where the last
// frame's camera saw its point, times the exposure over the frame interval (from the truth poses
// and the calibration, independently of lib/geometry/motion_blur).
TEST(RaycasterNode, WeighsSamplesByTheirMotionBlurGivenTheShutter) {
  const fs::path root = fs::temp_directory_path() / "relume_raycaster_blur_seq";
  const std::vector<Eigen::Isometry3d> truth = WriteSequence(root);
  const auto kept = RaycastSequence(root, ", shutter_s: 0.01");
  ASSERT_EQ(kept.size(), 10u);
  const double fx = 262.5, fy = 262.5, cx = 159.5, cy = 119.5, scale = 0.01 / 0.033333333;
  EXPECT_TRUE(kept[0]->samples.weight.empty()) << "the first frame's motion is not known";
  double lightest = 1;
  for (size_t k = 1; k < kept.size(); ++k) {
    const core::SurfaceSampleSet& s = kept[k]->samples;
    ASSERT_EQ(s.weight.size(), s.size()) << "frame " << k;
    const Eigen::Isometry3d last_from_world = truth[k - 1].inverse();
    for (size_t i = 0; i < s.size(); i += 101) {
      if (s.flags[i] & core::kSampleRejectMask) continue;
      const double u = s.pixel_index[i] % 320, v = s.pixel_index[i] / 320;
      const Eigen::Vector3d p = last_from_world * s.position_world[i].cast<double>();
      ASSERT_GT(p.z(), 0);
      const double blur =
          std::hypot(fx * p.x() / p.z() + cx - u, fy * p.y() / p.z() + cy - v) * scale;
      const double w = std::max(0.05, 1 / (1 + blur * blur / 4));
      EXPECT_NEAR(s.weight[i], w, 2e-3 * w + 1e-6) << "frame " << k << " sample " << i;
      lightest = std::min(lightest, w);
    }
  }
  EXPECT_LT(lightest, 0.9) << "the sequence's camera moves: some samples must blur";
}

}  // namespace
}  // namespace relume::geometry

#include "lib/illum/illumination_learner.h"
#include "lib/illum/model_file.h"

namespace relume::geometry {
namespace {

TEST(LearnGraph, LearnsASequenceSavesModelsAndWritesFeedback) {
  const fs::path root = fs::temp_directory_path() / "relume_learn_seq";
  WriteSequence(root);
  const fs::path out = root / "learned";
  graph::RunResult r = graph::RunGraph(graph::BuildGraph(graph::LoadLaunchFile(
      std::string(RELUME_SOURCE_DIR) + "/launch/learn.yaml", {{"dataset", root.string()},
                                                              {"out", out.string()},
                                                              {"feedback_every", "5"},
                                                              {"pixel_stride", "2"}})));
  ASSERT_TRUE(r.ok) << r.error;
  const auto learner = std::find_if(r.stats.begin(), r.stats.end(),
                                    [](const auto& n) { return n.name == "learner"; });
  ASSERT_NE(learner, r.stats.end());
  // tracking=passthrough: the tracker would only forward the log's poses, so it is left out.
  EXPECT_TRUE(std::none_of(r.stats.begin(), r.stats.end(),
                           [](const auto& n) { return n.name == "tracker"; }));
  EXPECT_EQ(learner->outputs[0].messages, 11u) << "one snapshot per frame, then the last field";
  EXPECT_EQ(learner->outputs[1].port, "last");
  EXPECT_EQ(learner->outputs[1].messages, 1u) << "the last field alone, once";
  EXPECT_TRUE(fs::exists(out / "feedback_0005.png"));
  // The feedback's PNG is sRGB-encoded, as the frames were: where the field answers, the codes
  // are the frames' (B, G, R) = (50, 60, 70), not the linear ones (8, 11, 16).
  const cv::Mat png = cv::imread((out / "feedback_0000.png").string(), cv::IMREAD_COLOR);
  ASSERT_FALSE(png.empty());
  size_t lit = 0, matching = 0;
  for (int y = 0; y < png.rows; ++y) {
    for (int x = 0; x < png.cols; ++x) {
      const cv::Vec3b c = png.at<cv::Vec3b>(y, x);
      if (c == cv::Vec3b(0, 0, 0)) continue;  // no estimate
      ++lit;
      matching += std::abs(c[0] - 50) <= 1 && std::abs(c[1] - 60) <= 1 && std::abs(c[2] - 70) <= 1;
    }
  }
  EXPECT_GT(lit, png.total() / 8);  // a pixel in four is sampled (pixel_stride 2)
  EXPECT_GT(matching, lit * 9 / 10);
  illum::IlluminationLearner l;
  illum::LoadModels((out / "models.bin").string(), &l);
  ASSERT_GT(l.models(), 100u);
  // The rendered colour was (B, G, R) = (50, 60, 70) everywhere: the estimate is its sRGB decode.
  const double expected_r = std::pow((70 / 255.0 + 0.055) / 1.055, 2.4);
  Eigen::Vector3d L;
  size_t checked = 0;
  for (size_t i = 0; i < l.models() && checked < 50; i += l.models() / 50 + 1, ++checked) {
    ASSERT_TRUE(l.Query(l.model(i).x_c, l.model(i).N_c, &L));
    EXPECT_NEAR(L.x(), expected_r, 1e-3);
  }
}

// learn.yaml with tracking=mesh_icp corrects the log's poses against the mesh before they are
// ray-cast. With every given pose 25 cm off along its optical axis, the ray-caster's depth test
// (2 cm + 2 % of the depth) refuses nearly every pixel as given; refined, it keeps as many as with
// the true poses.
TEST(LearnGraph, RefinesTheLogsPosesAgainstTheMeshWhenAsked) {
  const fs::path root = fs::temp_directory_path() / "relume_learn_refine";
  const std::vector<Eigen::Isometry3d> truth = WriteSequence(root);
  // learn.yaml, with the ray-caster's samples also kept by a sink.
  std::ifstream in(std::string(RELUME_SOURCE_DIR) + "/launch/learn.yaml");
  std::ofstream(root / "learn_sink.yaml")
      << std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>())
      << "  - {type: test_samples_sink, name: sink, remap: {in: samples}}\n";
  auto used = [&](const std::string& tracking) {
    test::TestLog::Get().Clear();
    graph::RunResult r = graph::RunGraph(graph::BuildGraph(graph::LoadLaunchFile(
        (root / "learn_sink.yaml").string(), {{"dataset", root.string()},
                                              {"out", (root / "out").string()},
                                              {"feedback_every", "0"},
                                              {"pixel_stride", "2"},
                                              {"tracking", tracking}})));
    EXPECT_TRUE(r.ok) << r.error;
    const bool tracked = std::any_of(r.stats.begin(), r.stats.end(), [](const auto& s) {
      return s.name == "tracker" && s.calls > 0;
    });
    EXPECT_EQ(tracked, tracking != "passthrough") << tracking;
    size_t n = 0;
    for (const auto& m : test::TestLog::Get().Kept("sink")) {
      n += std::static_pointer_cast<const msgs::SurfaceSamples>(m)->samples.counts.used;
    }
    test::TestLog::Get().Clear();
    return n;
  };
  const size_t exact = used("passthrough");
  {
    std::ofstream gt(root / "groundtruth.txt");
    for (size_t i = 0; i < truth.size(); ++i) {
      gt << io::FormatTumPose(1000000000LL + int64_t(i) * 33333333LL,
                              truth[i] * Eigen::Translation3d(0, 0, 0.25))
         << "\n";
    }
  }
  const size_t given = used("passthrough");
  const size_t refined = used("mesh_icp");
  EXPECT_GT(exact, 8u * 160 * 120 / 2);
  EXPECT_LT(given, exact / 10);
  EXPECT_NEAR(double(refined) / exact, 1, 0.02) << refined << " against " << exact;
  EXPECT_THROW(
      graph::BuildGraph(graph::LoadLaunchFile(
          std::string(RELUME_SOURCE_DIR) + "/launch/learn.yaml",
          {{"dataset", root.string()}, {"out", (root / "bad").string()}, {"tracking", "sonar"}})),
      std::exception);
}

// The feedback and confidence images are made only for a graph in which some node reads one
// of them; the confidence alone is enough.
TEST(LearnGraph, FeedbackIsMadeOnlyWhereSomeNodeReadsIt) {
  const fs::path root = fs::temp_directory_path() / "relume_learn_feedback_readers";
  WriteSequence(root);
  const std::string learn =
      "nodes:\n"
      "  - {type: dataset_replay, name: replay, params: {path: " +
      root.string() +
      "}}\n"
      "  - {type: raycaster, name: raycaster, params: {mesh: " +
      (root / "mesh" / "scene.ply").string() +
      ", pixel_stride: 4}}\n"
      "  - {type: illumination_learner, name: learner, params: "
      "{feedback_every: 1}}\n";
  auto feedbacks = [](const graph::RunResult& r) {
    for (const auto& n : r.stats) {
      if (n.name != "learner") continue;
      for (const auto& o : n.outputs) {
        if (o.port == "feedback") return static_cast<int64_t>(o.messages);
      }
    }
    return int64_t{-1};
  };
  graph::RunResult none =
      graph::RunGraph(graph::BuildGraph(graph::LoadLaunchString(learn, "no_readers.yaml")));
  ASSERT_TRUE(none.ok) << none.error;
  EXPECT_EQ(feedbacks(none), 0);
  const std::string with_reader =
      learn +
      "  - {type: image_writer, name: writer, remap: {image: confidence}, params: "
      "{pattern: \"" +
      (root / "conf_{seq:04}.exr").string() + "\"}}\n";
  graph::RunResult read =
      graph::RunGraph(graph::BuildGraph(graph::LoadLaunchString(with_reader, "reader.yaml")));
  ASSERT_TRUE(read.ok) << read.error;
  EXPECT_EQ(feedbacks(read), 10);
  EXPECT_TRUE(fs::exists(root / "conf_0009.exr"));
}

}  // namespace
}  // namespace relume::geometry
