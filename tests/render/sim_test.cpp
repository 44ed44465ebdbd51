// The camera simulator and the embedded default job.

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "lib/geometry/mesh_io.h"
#include "lib/geometry/pixel_rays.h"
#include "lib/graph/executor.h"
#include "lib/graph/graph.h"
#include "lib/graph/launch_file.h"
#include "lib/illum/illumination_learner.h"
#include "lib/illum/model_file.h"
#include "lib/io/calibration_io.h"
#include "lib/io/color_linearizer.h"
#include "lib/io/image_file.h"
#include "lib/io/rgbd_dataset.h"
#include "lib/render/sampling.h"
#include "lib/render/sim_path_tracer.h"
#include "lib/render/sim_scene.h"
#include "lib/render/sim_trajectory.h"

namespace relume::render {
namespace {

namespace fs = std::filesystem;

const std::string kScene = std::string(RELUME_SOURCE_DIR) + "/launch/default_scene/scene.yaml";

TEST(SimPathTracer, FurnaceOfEmittersSumsTheBounces) {
  // A closed box that emits Le everywhere with albedo rho: with D bounces, L = Le sum_k<=D rho^k.
  const fs::path p = fs::temp_directory_path() / "relume_furnace_scene.yaml";
  std::ofstream(p) << "parts:\n  - name: shell\n    box: {min_m: [-1, -1, -1], max_m: [1, 1, 1], "
                      "inward: true}\n    albedo: [0.5, 0.5, 0.5]\n    emission: [1, 1, 1]\n";
  const SimPathTracer tracer(std::make_shared<const SimScene>(LoadSimScene(p.string())));
  for (int bounces : {0, 1, 3, -1}) {
    // -1: 3 bounces, then Russian roulette: the converged sum, Le / (1 - rho).
    SimRenderParams params;
    params.max_bounces = bounces < 0 ? 3 : bounces;
    params.russian_roulette = bounces < 0;
    double sum = 0;
    const int n = 20000;
    for (int i = 0; i < n; ++i) {
      const SampleStream rng(1, 0, static_cast<uint64_t>(i), 0);
      const Eigen::Vector3f d =
          Eigen::Vector3f(rng.Get(5) - 0.5f, rng.Get(6) - 0.5f, rng.Get(7) - 0.5f);
      sum +=
          tracer
              .Radiance(geometry::Ray{Eigen::Vector3f(0.1f, 0.2f, -0.3f), d.normalized(), 0, 1e30f},
                        params, 0, static_cast<uint64_t>(i), 0)
              .x();
    }
    double expected = 0;
    for (int k = 0; k <= (bounces < 0 ? 64 : bounces); ++k) expected += std::pow(0.5, k);
    EXPECT_NEAR(sum / n, expected, 0.02 * expected) << bounces << " bounces";
  }
}

// Motion blur is the frame's light averaged over the shutter's time: a frame rendered through a
// shutter that turns the camera reads, pixel by pixel, as the mean of still frames at the
// shutter's instants (the independent answer), not as the still frame at its centre; its depth is
// the centre's.
TEST(SimPathTracer, AShutterThatMovesAveragesTheFramesOfItsInstants) {
  const SimPathTracer tracer(std::make_shared<const SimScene>(LoadSimScene(kScene)));
  core::CameraCalibration calib;
  calib.intrinsics = {64, 48, 52, 52, 31.5, 23.5, {}};
  const geometry::PixelRayTable rays(calib.intrinsics);
  const Eigen::Isometry3d centre =
      Eigen::Translation3d(0.2, -0.3, 1.4) * Eigen::AngleAxisd(-M_PI / 2, Eigen::Vector3d::UnitX());
  constexpr int kInstants = 8, kSppEach = 16;
  std::vector<Eigen::Isometry3d> shutter;
  for (int k = 0; k < kInstants; ++k) {
    // A turn of 12 degrees about the vertical while the shutter is open: 11 px at this focal.
    const double a = ((k + 0.5) / kInstants - 0.5) * 12 * M_PI / 180;
    shutter.push_back(Eigen::AngleAxisd(a, Eigen::Vector3d::UnitZ()) * centre);
  }
  SimRenderParams p;
  p.spp = kInstants * kSppEach;
  const SimFrame blurred = tracer.Render(rays, calib, centre, p, 3, shutter);
  SimRenderParams each = p;
  each.spp = kSppEach;
  cv::Mat mean = cv::Mat::zeros(48, 64, CV_32FC3);
  for (int k = 0; k < kInstants; ++k) {
    each.seed = 100 + k;
    mean += tracer.Render(rays, calib, shutter[k], each, 3).radiance_bgr / kInstants;
  }
  const SimFrame still = tracer.Render(rays, calib, centre, p, 3);
  SimRenderParams reseeded = p;
  reseeded.seed = 99;
  const cv::Mat still_again = tracer.Render(rays, calib, centre, reseeded, 3).radiance_bgr;
  // Compared where no emitter is in view either way (its radiance would dominate the sums). Two
  // renders of one still frame differ by the path tracer's noise alone: the floor.
  double off_mean = 0, off_still = 0, noise = 0;
  int n = 0;
  for (int v = 0; v < 48; ++v) {
    for (int u = 0; u < 64; ++u) {
      const cv::Vec3f b = blurred.radiance_bgr.at<cv::Vec3f>(v, u);
      const cv::Vec3f m = mean.at<cv::Vec3f>(v, u), c = still.radiance_bgr.at<cv::Vec3f>(v, u);
      if (std::max({b[0], b[1], b[2], m[0], m[1], m[2], c[0], c[1], c[2]}) > 1.0f) continue;
      off_mean += cv::norm(b - m, cv::NORM_L1);
      off_still += cv::norm(b - c, cv::NORM_L1);
      noise += cv::norm(c - still_again.at<cv::Vec3f>(v, u), cv::NORM_L1);
      ++n;
    }
  }
  ASSERT_GT(n, 64 * 48 / 2);
  EXPECT_LT(off_mean, 1.2 * noise)
      << "mean |blurred - mean of instants| " << off_mean / n << ", noise " << noise / n;
  EXPECT_GT(off_still, 1.6 * noise)
      << "mean |blurred - still| " << off_still / n << ", noise " << noise / n;
  EXPECT_EQ(cv::norm(blurred.depth_raw, still.depth_raw, cv::NORM_INF), 0);
}

// An uneven pace moves the camera along the same path, each phase starting and ending where an
// even one does, with its step from frame to frame swinging between 1 - s and 1 + s times the
// even step (the derivative of the pacing, a closed form).
TEST(SimTrajectory, AnUnevenPaceKeepsThePathAndItsPhasesAndSwingsTheStep) {
  SimTrajectory even;
  even.frames = 160;
  even.learn_frames = 100;
  SimTrajectory uneven = even;
  uneven.pace_swing = 0.8;
  uneven.pace_period_frames = 25;
  for (const double i : {0.0, 100.0, 160.0}) {
    EXPECT_TRUE(uneven.PoseAt(i).isApprox(even.PoseAt(i), 1e-12)) << "frame " << i;
  }
  // The outward phase circles at an even rate in its first two thirds: the step's length there
  // is the rate of the pacing times the even step.
  double slowest = 1e9, fastest = 0;
  for (int i = 0; i < 60; ++i) {
    const double step =
        (uneven.PoseAt(i + 1e-3).translation() - uneven.PoseAt(i).translation()).norm();
    const double even_step =
        (even.PoseAt(i + 1e-3).translation() - even.PoseAt(i).translation()).norm();
    slowest = std::min(slowest, step / even_step);
    fastest = std::max(fastest, step / even_step);
  }
  EXPECT_NEAR(slowest, 0.2, 0.02);
  EXPECT_NEAR(fastest, 1.8, 0.02);
}

TEST(SimScene, ShippedRoomMeshIsTheScenesGeometry) {
  const SimScene s = LoadSimScene(kScene);
  const core::TriangleMesh ply =
      geometry::LoadMesh(std::string(RELUME_SOURCE_DIR) + "/launch/default_scene/room.ply");
  ASSERT_EQ(ply.triangles.size(), s.mesh.triangles.size())
      << "regenerate with: relume sim-mesh launch/default_scene/scene.yaml "
         "launch/default_scene/room.ply";
  auto centroids = [](const core::TriangleMesh& m) {
    std::vector<std::array<float, 3>> c;
    for (const auto& t : m.triangles) {
      const Eigen::Vector3f x = (m.vertices[t[0]] + m.vertices[t[1]] + m.vertices[t[2]]) / 3;
      c.push_back({std::round(x.x() * 1e4f), std::round(x.y() * 1e4f), std::round(x.z() * 1e4f)});
    }
    std::sort(c.begin(), c.end());
    return c;
  };
  EXPECT_EQ(centroids(ply), centroids(s.mesh));
}

TEST(SimScene, ErrorsNameTheFileAndThePart) {
  const fs::path p = fs::temp_directory_path() / "relume_bad_scene.yaml";
  std::ofstream(p)
      << "parts:\n  - name: lamp\n    quad: {corner_m: [0, 0, 0], edge_u_m: [1, 0, 0]}\n";
  try {
    LoadSimScene(p.string());
    FAIL() << "no error";
  } catch (const SceneFileError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find(p.string()), std::string::npos) << m;
    EXPECT_NE(m.find("lamp"), std::string::npos) << m;
    EXPECT_NE(m.find("edge_v_m"), std::string::npos) << m;
  }
}

TEST(DefaultJob, LearnsTheSimulatedRoomAndRendersArFrames) {
  const fs::path out = fs::temp_directory_path() / "relume_default_job";
  fs::remove_all(out);
  graph::RunResult r = graph::RunGraph(graph::BuildGraph(
      graph::LoadLaunchFile(std::string(RELUME_SOURCE_DIR) + "/launch/default.yaml",
                            {{"out", out.string()}, {"frames", "16"}, {"learn_frames", "12"}})));
  ASSERT_TRUE(r.ok) << r.error;
  for (int i = 0; i < 16; ++i) {
    char name[32];
    std::snprintf(name, sizeof name, "ar_%04d.png", i);
    const cv::Mat ar = cv::imread((out / "ar" / name).string());
    ASSERT_FALSE(ar.empty()) << name;
  }
  nlohmann::json j;
  std::ifstream(out / "ar_summary.json") >> j;
  EXPECT_EQ(j["frames_rendered"].get<int>(), 4);
  EXPECT_EQ(j["frames_passed_through"].get<int>(), 12);
  EXPECT_EQ(j["objects"].get<int>(), 3);
  // The lamp and the window saturate: the emitter fitter found them, and they lit the frames.
  ASSERT_TRUE(j.contains("emitters"));
  EXPECT_EQ(j["emitters"]["emitters"].size(), 2u);
  // Independent answer for the learning: the simulator's own path tracer, converged at each
  // sampled model's centre, seen along its normal.
  illum::IlluminationLearner l;
  illum::LoadModels((out / "models.bin").string(), &l);
  ASSERT_GT(l.models(), 1000u);
  const SimPathTracer tracer(std::make_shared<const SimScene>(LoadSimScene(kScene)));
  SimRenderParams params;
  std::vector<double> rel;
  for (size_t i = 0; i < l.models(); i += l.models() / 150) {
    const auto& m = l.model(i);
    Eigen::Vector3d L;
    if (!l.Query(m.x_c, m.N_c, &L)) continue;
    const Eigen::Vector3f origin = m.x_c.cast<float>() + 0.05f * m.N_c;
    Eigen::Vector3f truth = Eigen::Vector3f::Zero();
    for (int s = 0; s < 256; ++s) {
      truth += tracer.Radiance(geometry::Ray{origin, -m.N_c, 0, 1e30f}, params, 99, i, s);
    }
    truth /= 256;
    if (truth.maxCoeff() >= 0.95f) continue;  // saturated in the camera: not learnable
    rel.push_back((L.cast<float>() - truth).norm() / std::max(0.02f, truth.norm()));
  }
  ASSERT_GT(rel.size(), 100u);
  std::nth_element(rel.begin(), rel.begin() + rel.size() / 2, rel.end());
  EXPECT_LT(rel[rel.size() / 2], 0.1) << "median relative error of the learned radiance";
}

// The default job with the camera's auto exposure on: the AR renderer composites each frame at
// the gain the learner fitted to it (its stats input, wired by name), which tracks the camera's
// true gain, so the objects brighten and darken with the frame they are in.
TEST(DefaultJob, CompositesEachArFrameAtItsCamerasGain) {
  const fs::path out = fs::temp_directory_path() / "relume_default_job_ae";
  fs::remove_all(out);
  fs::create_directories(out);
  // launch/default.yaml with auto exposure on its sim_camera.
  const std::string launch = std::string(RELUME_SOURCE_DIR) + "/launch";
  std::ifstream in(launch + "/default.yaml");
  std::string yaml((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const std::string camera = "learn_frames: $(arg learn_frames)}";
  ASSERT_NE(yaml.find(camera), std::string::npos);
  yaml.replace(yaml.find(camera), camera.size(),
               "learn_frames: $(arg learn_frames), ae_rate: 0.3, ae_target: 0.3, effects_truth: " +
                   (out / "truth.json").string() + "}");
  std::ofstream(out / "default_ae.yaml") << yaml;
  graph::RunResult r = graph::RunGraph(graph::BuildGraph(graph::LoadLaunchFile(
      (out / "default_ae.yaml").string(), {{"out", out.string()},
                                           {"frames", "16"},
                                           {"learn_frames", "12"},
                                           {"scene", launch + "/default_scene/scene.yaml"},
                                           {"mesh", launch + "/default_scene/room.ply"},
                                           {"objects", launch + "/default_scene/objects.yaml"}})));
  ASSERT_TRUE(r.ok) << r.error;
  nlohmann::json summary, truth;
  std::ifstream(out / "ar_summary.json") >> summary;
  std::ifstream(out / "truth.json") >> truth;
  const auto& gains = summary["frame_gains"];
  ASSERT_EQ(gains.size(), 4u);
  double moved = 0;
  for (const auto& g : gains) {
    const size_t seq = g[0].get<size_t>();
    for (int c = 0; c < 3; ++c) {
      const double t = truth["frames"][seq]["gain_rgb"][c].get<double>() /
                       truth["frames"][0]["gain_rgb"][c].get<double>();
      moved = std::max(moved, std::abs(t - 1));
      EXPECT_NEAR(g[c + 1].get<double>() / t, 1, 0.12) << "frame " << seq << " channel " << c;
    }
  }
  EXPECT_GT(moved, 0.2) << "the exposure must move for the test to mean anything";
  // The live feedback is at its frame's exposure too: against the recorded frame 8, each
  // channel's median ratio is about 1 where the field answers and the frame is not clipped. At
  // the field's scale it would be 1 over the camera's gain since frame 0.
  const io::RgbdDataset ds = io::OpenRgbdDataset((out / "sequence").string());
  const core::CameraCalibration calib = io::LoadCalibration(ds.calibration_path);
  const io::ColorLinearizer linear(calib);
  const cv::Mat frame = io::LoadFrameImages(ds.frames.at(8), ds.layout, calib.intrinsics.width,
                                            calib.intrinsics.height)
                            .color_bgr8;
  const cv::Mat feedback = io::ReadImage((out / "feedback" / "feedback_0008.exr").string());
  ASSERT_EQ(feedback.type(), CV_32FC3);
  ASSERT_EQ(feedback.size(), frame.size());
  for (int c = 0; c < 3; ++c) {
    std::vector<double> ratio;
    for (int y = 0; y < frame.rows; ++y) {
      for (int x = 0; x < frame.cols; ++x) {
        const uint8_t code = frame.at<cv::Vec3b>(y, x)[c];
        const float e = feedback.at<cv::Vec3f>(y, x)[c];
        if (code < 20 || code > 240 || !std::isfinite(e)) continue;
        ratio.push_back(e / linear.Linear(code));
      }
    }
    ASSERT_GT(ratio.size(), frame.total() / 4) << c;
    std::nth_element(ratio.begin(), ratio.begin() + ratio.size() / 2, ratio.end());
    const double g = truth["frames"][8]["gain_rgb"][2 - c].get<double>() /
                     truth["frames"][0]["gain_rgb"][2 - c].get<double>();
    EXPECT_NEAR(ratio[ratio.size() / 2], 1, 0.1)
        << "BGR channel " << c << ": the camera's gain since frame 0 is " << g;
  }
}

}  // namespace
}  // namespace relume::render
