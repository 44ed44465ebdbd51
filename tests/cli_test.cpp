// The relume CLI, run in-process: exit codes and messages a user sees.
#include "apps/relume/cli.h"

#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

namespace relume::cli {
namespace {

namespace fs = std::filesystem;

int RunCli(std::vector<std::string> words, std::string* err = nullptr, std::string* out = nullptr) {
  std::vector<char*> argv;
  words.insert(words.begin(), "relume");
  for (auto& w : words) argv.push_back(w.data());
  testing::internal::CaptureStderr();
  testing::internal::CaptureStdout();
  int rc = RelumeMain(static_cast<int>(argv.size()), argv.data());
  std::string e = testing::internal::GetCapturedStderr();
  std::string o = testing::internal::GetCapturedStdout();
  if (err) *err = e;
  if (out) *out = o;
  return rc;
}

fs::path Write(const std::string& name, const std::string& text) {
  fs::path dir = fs::temp_directory_path() / "relume_cli_test";
  fs::create_directories(dir);
  std::ofstream(dir / name) << text;
  return dir / name;
}

TEST(Cli, RunsAGraphAndWritesStatistics) {
  fs::path launch =
      Write("ok.yaml",
            "args: {n: 4}\nnodes:\n  - {type: test_source, name: src, params: {count: $(arg n)}}\n"
            "  - {type: test_sink, name: sink, remap: {in: out}}\n");
  fs::path stats = launch.parent_path() / "stats.json";
  fs::remove(stats);
  std::string err;
  ASSERT_EQ(RunCli({"run", launch.string(), "n=9", "--stats", stats.string()}, &err), 0) << err;
  std::ifstream in(stats);
  ASSERT_TRUE(in) << "no statistics file";
  nlohmann::json j = nlohmann::json::parse(in);
  EXPECT_EQ(j["nodes"][1]["inputs"][0]["messages"], 9);
  EXPECT_NE(err.find("sink"), std::string::npos) << "statistics table missing: " << err;
}

TEST(Cli, ThrowingNodeExitsNonZeroNamingTheNode) {
  fs::path launch = Write("fail.yaml",
                          "nodes:\n  - {type: test_source, name: src, params: {endless: true}}\n"
                          "  - {type: test_relay, name: broken_relay, params: {throw_at: 2}, "
                          "remap: {in: out, out: o1}}\n");
  std::string err;
  EXPECT_EQ(RunCli({"run", launch.string(), "--stats", ""}, &err), 1);
  EXPECT_NE(err.find("node 'broken_relay'"), std::string::npos) << err;
  EXPECT_NE(err.find("injected failure"), std::string::npos) << err;
}

TEST(Cli, BadLaunchFileExitsTwoWithLocation) {
  fs::path launch = Write("bad.yaml", "nodes:\n  - type: no_such_node\n");
  std::string err;
  EXPECT_EQ(RunCli({"run", launch.string(), "--stats", ""}, &err), 2);
  EXPECT_NE(err.find("bad.yaml:2"), std::string::npos) << err;
  EXPECT_NE(err.find("unknown node type 'no_such_node'"), std::string::npos) << err;
  EXPECT_EQ(RunCli({"run", launch.string(), "oops", "--stats", ""}, &err), 2);
  EXPECT_NE(err.find("key=value"), std::string::npos) << err;
}

TEST(Cli, NodesListsPortsAndParametersFromDeclarations) {
  std::string out;
  ASSERT_EQ(RunCli({"nodes"}, nullptr, &out), 0);
  EXPECT_NE(out.find("test_pattern_camera"), std::string::npos);
  EXPECT_NE(out.find("frame : RgbdFrame"), std::string::npos) << out;
  EXPECT_NE(out.find("width : int = 640 [px]"), std::string::npos) << out;
  ASSERT_EQ(RunCli({"nodes", "test_relay"}, nullptr, &out), 0);
  EXPECT_NE(out.find("in : ImageMsg"), std::string::npos) << out;
  EXPECT_EQ(RunCli({"nodes", "nonexistent"}), 2);
}

TEST(Cli, TrackingMetricsAndSimMeshNameTheBadFile) {
  const fs::path good = Write("gt.txt", "1.0 0 0 0 0 0 0 1\n2.0 1 0 0 0 0 0 1\n");
  const fs::path bad = Write("est.txt", "1.0 0 0 0 0 0 0 1\n2.0 1 0 x 0 0 0 1\n");
  const fs::path scale = Write("scaled.txt", "1.0 0 0 0 0 0 0 2\n");
  std::string err;
  EXPECT_EQ(RunCli({"tracking-metrics", bad.string(), good.string()}, &err), 2);
  EXPECT_NE(err.find(bad.string() + ":2"), std::string::npos) << err;
  EXPECT_EQ(RunCli({"tracking-metrics", scale.string(), good.string()}, &err), 2);
  EXPECT_NE(err.find("not unit length"), std::string::npos) << err;
  EXPECT_EQ(RunCli({"tracking-metrics", "/no/such.txt", good.string()}, &err), 2);
  EXPECT_NE(err.find("/no/such.txt"), std::string::npos) << err;
  const fs::path scene =
      Write("scene.yaml", "parts:\n  - name: floor\n    quad: {corner_m: [0, 0]}\n");
  EXPECT_EQ(RunCli({"sim-mesh", scene.string(), (scene.parent_path() / "o.ply").string()}, &err),
            2);
  EXPECT_NE(err.find(scene.string()), std::string::npos) << err;
  EXPECT_NE(err.find("corner_m"), std::string::npos) << err;
  EXPECT_EQ(RunCli({"sim-mesh", "/no/scene.yaml", "/tmp/o.ply"}, &err), 2);
  EXPECT_NE(err.find("/no/scene.yaml"), std::string::npos) << err;
}

TEST(Cli, HelpOnEachSubcommand) {
  std::string out;
  EXPECT_EQ(RunCli({"--help"}, nullptr, &out), 0);
  EXPECT_NE(out.find("run"), std::string::npos);
  EXPECT_EQ(RunCli({"run", "--help"}, nullptr, &out), 0);
  EXPECT_NE(out.find("key=value"), std::string::npos) << out;
  EXPECT_EQ(RunCli({"nodes", "--help"}, nullptr, &out), 0);
  EXPECT_EQ(RunCli({}), 2);
}

}  // namespace
}  // namespace relume::cli

// ---- relume evaluate ----

#include <opencv2/imgcodecs.hpp>

#include "lib/eval/reference_noise.h"
#include "lib/io/calibration_io.h"
#include "lib/io/image_file.h"
#include "lib/io/rgbd_dataset.h"
#include "lib/render/sim_path_tracer.h"

namespace relume::cli {
namespace {

TEST(Evaluate, NamesTheFileADatasetLacks) {
  const fs::path ds = fs::temp_directory_path() / "relume_eval_missing";
  fs::remove_all(ds);
  fs::create_directories(ds);
  std::ofstream(ds / "rgb.txt") << "0.0 rgb/0.png\n";
  std::string err;
  EXPECT_EQ(RunCli({"evaluate", "--dataset", ds.string(), "--out", (ds / "out").string()}, &err),
            2);
  EXPECT_NE(err.find((ds / "calib" / "camera.yaml").string()), std::string::npos) << err;
  // A folder in neither layout is named as such.
  fs::remove(ds / "rgb.txt");
  EXPECT_EQ(RunCli({"evaluate", "--dataset", ds.string(), "--out", (ds / "out").string()}, &err),
            2);
  EXPECT_NE(err.find("expected rgb.txt (TUM layout) or frame-NNNNNN.color.png"), std::string::npos)
      << err;
  EXPECT_EQ(
      RunCli({"evaluate", "--dataset", ds.string(), "--out", (ds / "out").string(), "colour=blue"},
             &err),
      2);
  EXPECT_NE(err.find("colour"), std::string::npos) << err;
}

TEST(Evaluate, EndToEndOnASimulatedSequenceAndAnIndependentScorer) {
  const fs::path tmp = fs::temp_directory_path() / "relume_eval_sim";
  fs::remove_all(tmp);
  ASSERT_EQ(
      RunCli({"run", std::string(RELUME_SOURCE_DIR) + "/launch/default.yaml",
              "out=" + (tmp / "job").string(), "frames=10", "learn_frames=10", "--stats", ""}),
      0);
  // The shipped graph writes the confidence image beside the feedback: in [0, 1] where the mesh
  // is seen, NaN elsewhere; after eight frames some of the room is trusted, and some is not.
  {
    const cv::Mat c = io::ReadImage((tmp / "job" / "feedback" / "confidence_0008.exr").string());
    ASSERT_EQ(c.type(), CV_32FC1);
    int finite = 0, high = 0, low = 0;
    for (int y = 0; y < c.rows; ++y) {
      for (int x = 0; x < c.cols; ++x) {
        const float v = c.at<float>(y, x);
        if (std::isnan(v)) continue;
        ASSERT_TRUE(v >= 0 && v <= 1) << v;
        ++finite;
        high += v > 0.3;
        low += v < 0.1;
      }
    }
    EXPECT_GT(finite, c.total() / 2);
    EXPECT_GT(high, 0);
    EXPECT_GT(low, 0);
  }
  const fs::path ds = tmp / "job" / "sequence";
  fs::create_directories(ds / "mesh");
  fs::create_directories(ds / "eval");
  fs::copy_file(std::string(RELUME_SOURCE_DIR) + "/launch/default_scene/room.ply",
                ds / "mesh" / "scene.ply");
  // One held-out view: the first frame's pose, rendered converged by the simulator itself.
  const Eigen::Vector3d p(0.9, 0, 1.4), z = Eigen::Vector3d(std::cos(0.6), std::sin(0.6), 0);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  const Eigen::Vector3d x = z.cross(Eigen::Vector3d::UnitZ()).normalized();
  T.linear().col(0) = x;
  T.linear().col(1) = z.cross(x);
  T.linear().col(2) = z;
  T.translation() = p;
  nlohmann::json views = nlohmann::json::array();
  nlohmann::json pose = nlohmann::json::array();
  for (int r = 0; r < 4; ++r) {
    pose.push_back({T.matrix()(r, 0), T.matrix()(r, 1), T.matrix()(r, 2), T.matrix()(r, 3)});
  }
  views.push_back({{"name", "view0"}, {"pose", pose}});
  std::ofstream(ds / "eval" / "views.json") << views.dump();
  const core::CameraCalibration calib =
      io::LoadCalibration((ds / "calib" / "camera.yaml").string());
  const render::SimPathTracer tracer(std::make_shared<const render::SimScene>(
      render::LoadSimScene(std::string(RELUME_SOURCE_DIR) + "/launch/default_scene/scene.yaml")));
  render::SimRenderParams sp;
  sp.spp = 32;
  const render::SimFrame truth =
      tracer.Render(geometry::PixelRayTable(calib.intrinsics), calib, T, sp, 1000);
  io::WriteImage((ds / "eval" / "view0_real_linear.exr").string(), truth.radiance_bgr);
  cv::imwrite((ds / "eval" / "view0_real.png").string(), truth.color_bgr8);

  const fs::path out = tmp / "report";
  std::string err, sout;
  ASSERT_EQ(RunCli({"evaluate", "--dataset", ds.string(), "--out", out.string(), "eval_every=5"},
                   &err, &sout),
            0)
      << err;
  nlohmann::json r;
  std::ifstream(out / "report.json") >> r;
  for (const char* key : {"ms_per_frame_median", "ms_per_frame_p90", "models", "model_bytes"}) {
    EXPECT_TRUE(r["learning"].contains(key)) << key;
  }
  EXPECT_GT(r["learning"]["models"].get<int>(), 500);
  EXPECT_FALSE(r.contains("ar")) << "no virtual objects: no AR section";
  EXPECT_TRUE(r.contains("ar_left_out")) << "the report says why it has no AR";
  for (const auto& point : r["learning"]["curve"]) {
    ASSERT_TRUE(point["psnr_mean"].is_number()) << point.dump();
    EXPECT_LT(point["psnr_mean"].get<double>(), 100.0) << "a point without coverage was plotted";
  }
  // What was scored is a graph a user can run: running it again gives the same figures.
  ASSERT_TRUE(fs::exists(out / "evaluate.launch.yaml"));
  ASSERT_EQ(RunCli({"run", (out / "evaluate.launch.yaml").string(), "-q", "--stats", ""}), 0);
  nlohmann::json again;
  std::ifstream(out / "report.json") >> again;
  EXPECT_EQ(again["estimate"]["psnr_mean"], r["estimate"]["psnr_mean"]);
  EXPECT_EQ(again["learning"]["models"], r["learning"]["models"]);
  for (size_t k = 0; k < r["baselines"].size(); ++k) {
    EXPECT_EQ(again["baselines"][k]["name"], r["baselines"][k]["name"]);
    EXPECT_EQ(again["baselines"][k]["psnr_mean"], r["baselines"][k]["psnr_mean"]);
  }
  ASSERT_GE(r["baselines"].size(), 5u);
  for (const auto& b : r["baselines"]) {
    for (const char* key : {"name", "psnr_mean", "bytes", "ms_per_frame_median"}) {
      EXPECT_TRUE(b.contains(key)) << key;
    }
  }
  // Independent scorer: the written estimate against the truth, on unsaturated pixels.
  const cv::Mat est = io::ReadImage((out / "view0_estimate.exr").string());
  const cv::Mat gt = truth.radiance_bgr;
  double sq = 0;
  size_t n = 0;
  for (int v = 0; v < gt.rows; ++v) {
    for (int u = 0; u < gt.cols; ++u) {
      const cv::Vec3f g = gt.at<cv::Vec3f>(v, u), e = est.at<cv::Vec3f>(v, u);
      if (!(std::max({g[0], g[1], g[2]}) < 1.0f) || !std::isfinite(e[0])) continue;
      for (int k = 0; k < 3; ++k) sq += std::pow(static_cast<double>(e[k]) - g[k], 2);
      n += 3;
    }
  }
  ASSERT_GT(n, 3000u);
  const double psnr = 10 * std::log10(1.0 / (sq / n));
  EXPECT_NEAR(r["estimate"]["psnr_mean"].get<double>(), psnr, 0.05);
  // The view's own noise, as its estimator reads it, reaches the report (the estimator is
  // checked against known noise in tests/eval/reference_noise_test.cpp).
  const double floor_db = eval::ReferenceNoisePsnr(eval::ReferenceNoiseSigma(gt));
  ASSERT_TRUE(std::isfinite(floor_db));
  EXPECT_NEAR(r["views"][0]["estimate"]["reference_noise_psnr"].get<double>(), floor_db, 1e-9);
  EXPECT_NEAR(r["estimate"]["reference_noise_psnr_mean"].get<double>(), floor_db, 1e-9);
  EXPECT_GT(psnr, 20.0) << "the learned estimate resembles the converged render";
  const std::string html = [&] {
    std::ifstream h(out / "report.html");
    return std::string(std::istreambuf_iterator<char>(h), {});
  }();
  for (const char* png :
       {"plot_learning.png", "plot_memory.png", "view0_estimate.png", "view0_error.png"}) {
    EXPECT_NE(html.find(png), std::string::npos) << png;
    EXPECT_TRUE(fs::exists(out / png)) << png;
  }
}

// A camera with auto exposure, recorded by `relume simulate` with its true gains, and scored by
// `relume evaluate` as a user runs it, without naming the gain: the learner fits each frame's
// gain by default, its fits track the truth, and the field keeps the first frame's scale (with
// the fit turned off, it learns the exposure changes as light). The held-out views were recorded
// at the camera's gain then, as a real camera's are: each is predicted at the learned frames'
// gain at its stamp, and, where views.json gives no stamps, at the gain of those that saw what
// it sees.
TEST(Evaluate, AnAutoExposureSequenceIsLearnedAtOneScaleByDefault) {
  const fs::path tmp = fs::temp_directory_path() / "relume_eval_auto_exposure";
  fs::remove_all(tmp);
  std::string err;
  ASSERT_EQ(
      RunCli({"simulate", "--scene",
              std::string(RELUME_SOURCE_DIR) + "/launch/default_scene/scene.yaml", "--out",
              (tmp / "seq").string(), "frames=20", "learn_frames=20", "views=2", "view_spp=16",
              "width=160", "height=120", "focal_px=130", "ae_rate=0.3", "ae_target=0.3"},
             &err),
      0)
      << err;
  auto evaluate = [&](const std::string& out, std::vector<std::string> extra) {
    std::vector<std::string> words = {"evaluate",   "--dataset",          (tmp / "seq").string(),
                                      "--out",      (tmp / out).string(), "ablation=false",
                                      "voxel_mm=20"};
    words.insert(words.end(), extra.begin(), extra.end());
    std::string e;
    EXPECT_EQ(RunCli(words, &e), 0) << e;
    nlohmann::json r;
    std::ifstream(tmp / out / "report.json") >> r;
    return r;
  };
  const nlohmann::json on = evaluate("default", {});
  const nlohmann::json off = evaluate("off", {"photometric_gain=false"});
  nlohmann::json truth;
  std::ifstream(tmp / "seq" / "effects_truth.json") >> truth;
  const auto& frames = truth["frames"];
  const double last_true = frames[frames.size() - 1]["gain_rgb"][0].get<double>();
  ASSERT_GT(last_true, 1.3) << "the sequence's exposure must move for the test to mean anything";
  const auto& gains = on["learning"]["frame_gains"];
  ASSERT_GE(gains.size(), 15u);
  double worst = 0;
  for (const auto& g : gains) {
    const size_t seq = g[0].get<size_t>();
    for (int c = 0; c < 3; ++c) {
      const double t =
          frames[seq]["gain_rgb"][c].get<double>() / frames[0]["gain_rgb"][c].get<double>();
      worst = std::max(worst, std::abs(g[c + 1].get<double>() / t - 1));
    }
  }
  EXPECT_LT(worst, 0.12) << "fitted gains against the true ones";
  EXPECT_TRUE(off["learning"]["frame_gains"].empty());
  const double psnr_on = on["estimate"]["psnr_mean"].get<double>();
  const double psnr_off = off["estimate"]["psnr_mean"].get<double>();
  const double aligned_on = on["estimate"]["psnr_aligned_mean"].get<double>();
  std::cout << "[ figures  ] worst gain error " << worst << "; estimate " << psnr_on
            << " dB by default (gain-aligned " << aligned_on << "), " << psnr_off
            << " dB with the gain off\n";
  EXPECT_GT(psnr_on, psnr_off);
  EXPECT_GT(aligned_on, off["estimate"]["psnr_aligned_mean"].get<double>());
  // The view's predicted gain is the true one, so aligning it to its truth changes little.
  EXPECT_NEAR(psnr_on, aligned_on, 0.3);
  nlohmann::json views;
  std::ifstream(tmp / "seq" / "eval" / "views.json") >> views;
  auto expect_true_view_gains = [&](const nlohmann::json& report) {
    ASSERT_EQ(report["views"].size(), views.size());
    for (size_t k = 0; k < views.size(); ++k) {
      const auto& truth_gain = frames[std::lround(views[k]["frame"].get<double>())]["gain_rgb"];
      const auto& predicted = report["views"][k]["estimate"]["view_gain_rgb"];
      for (int c = 0; c < 3; ++c) {
        EXPECT_NEAR(predicted[c].get<double>() / truth_gain[c].get<double>(), 1, 0.05)
            << "view " << k << " channel " << c;
      }
    }
  };
  EXPECT_EQ(on["learning"]["view_gain_from"], "stamp");
  expect_true_view_gains(on);
  // Without stamps, each view is predicted from the learned frames that saw what it sees.
  for (auto& v : views) v.erase("stamp");
  std::ofstream(tmp / "seq" / "eval" / "views.json") << views.dump();
  const nlohmann::json unstamped = evaluate("unstamped", {});
  EXPECT_EQ(unstamped["learning"]["view_gain_from"], "nearest_views");
  expect_true_view_gains(unstamped);
  std::string bad;
  EXPECT_EQ(RunCli({"simulate", "--scene",
                    std::string(RELUME_SOURCE_DIR) + "/launch/default_scene/scene.yaml", "--out",
                    (tmp / "bad").string(), "view_stamps=maybe"},
                   &bad),
            2);
  EXPECT_NE(bad.find("view_stamps"), std::string::npos) << bad;
}

// A small sim log of the default scene (160x120, two held-out views), every frame learned.
int SimulateSmallSequence(const fs::path& out, int frames, std::string* err,
                          const std::vector<std::string>& effects = {}) {
  const std::string n = std::to_string(frames);
  std::vector<std::string> words = {
      "simulate",
      "--scene",
      std::string(RELUME_SOURCE_DIR) + "/launch/default_scene/scene.yaml",
      "--out",
      out.string(),
      "frames=" + n,
      "learn_frames=" + n,
      "views=2",
      "view_spp=16",
      "width=160",
      "height=120",
      "focal_px=130"};
  words.insert(words.end(), effects.begin(), effects.end());
  return RunCli(words, err);
}

// view_turn_deg turns each held-out view off the trajectory about its own vertical axis, left
// and right in turn; the recorded frames keep their poses.
TEST(Simulate, TurnsTheViewsOffTheTrajectoryWhenAsked) {
  const fs::path tmp = fs::temp_directory_path() / "relume_sim_view_turn";
  fs::remove_all(tmp);
  std::string err;
  ASSERT_EQ(SimulateSmallSequence(tmp / "on", 4, &err), 0) << err;
  ASSERT_EQ(SimulateSmallSequence(tmp / "turned", 4, &err, {"view_turn_deg=12"}), 0) << err;
  auto poses = [](const fs::path& d) {
    nlohmann::json views;
    std::ifstream(d / "eval" / "views.json") >> views;
    std::vector<Eigen::Isometry3d> T;
    for (const auto& v : views) {
      Eigen::Matrix4d M;
      for (int r = 0; r < 4; ++r) {
        for (int c = 0; c < 4; ++c) M(r, c) = v["pose"][r][c].get<double>();
      }
      T.emplace_back(M);
    }
    return T;
  };
  const std::vector<Eigen::Isometry3d> on = poses(tmp / "on"), turned = poses(tmp / "turned");
  ASSERT_EQ(on.size(), 2u);
  ASSERT_EQ(turned.size(), 2u);
  for (size_t k = 0; k < 2; ++k) {
    const Eigen::AngleAxisd turn((on[k].inverse() * turned[k]).linear());
    EXPECT_NEAR(turn.angle() * 180 / M_PI, 12, 1e-6) << k;
    EXPECT_NEAR(std::abs(turn.axis().y()), 1, 1e-9) << k;
    EXPECT_NEAR((on[k].translation() - turned[k].translation()).norm(), 0, 1e-12) << k;
  }
  const Eigen::AngleAxisd first((on[0].inverse() * turned[0]).linear());
  const Eigen::AngleAxisd second((on[1].inverse() * turned[1]).linear());
  EXPECT_LT(first.axis().y() * second.axis().y(), 0) << "left and right in turn";
  EXPECT_EQ(RunCli({"simulate", "--scene",
                    std::string(RELUME_SOURCE_DIR) + "/launch/default_scene/scene.yaml", "--out",
                    (tmp / "bad").string(), "view_turn_deg=60"},
                   &err),
            2);
  EXPECT_NE(err.find("view_turn_deg"), std::string::npos) << err;
}

// `relume evaluate` on a SimulateSmallSequence log with rig_fit=`rig_fit`, quickly (20 mm voxels,
// no ablation, one path sample); its report.
nlohmann::json EvaluateSmallSequence(const fs::path& dataset, const fs::path& out,
                                     const std::string& rig_fit) {
  std::string e, o;
  EXPECT_EQ(RunCli({"evaluate", "--dataset", dataset.string(), "--out", out.string(), "voxel_mm=20",
                    "ablation=false", "max_spp=1", "rig_fit=" + rig_fit},
                   &e, &o),
            0)
      << e;
  nlohmann::json r;
  std::ifstream(out / "report.json") >> r;
  return r;
}

// A Kinect-like rig (the colour lens 25 mm from the depth lens, turned a degree) logged with the
// depth camera's poses, as 7-Scenes logs are (sim_camera poses_of=depth): scored as it comes,
// the colour rays miss by pixels; `relume evaluate` fits the colour camera's place on the rig by
// default and scores nearly as well as with the true extrinsic declared.
TEST(Evaluate, FitsTheColourCamerasPlaceOnARigLoggedWithItsDepthCamerasPoses) {
  const fs::path tmp = fs::temp_directory_path() / "relume_eval_rig";
  fs::remove_all(tmp);
  std::string err;
  const std::vector<std::string> rig = {"depth_offset_m=0.025", "depth_offset_deg=1",
                                        "poses_of=depth"};
  ASSERT_EQ(SimulateSmallSequence(tmp / "depth_poses", 24, &err, rig), 0) << err;
  std::vector<std::string> declare = rig;
  declare.push_back("report_depth_extrinsic=true");  // tracked_from_color and the depth camera
  ASSERT_EQ(SimulateSmallSequence(tmp / "declared", 24, &err, declare), 0) << err;
  auto evaluate = [&](const fs::path& dataset, const std::string& out, const std::string& fit) {
    return EvaluateSmallSequence(dataset, tmp / out, fit);
  };
  const nlohmann::json declared = evaluate(tmp / "declared", "declared", "auto");
  const nlohmann::json off = evaluate(tmp / "depth_poses", "off", "off");
  const nlohmann::json fitted = evaluate(tmp / "depth_poses", "fitted", "auto");
  EXPECT_FALSE(declared.contains("rig")) << "a declared depth camera is not fitted";
  EXPECT_FALSE(off.contains("rig"));
  ASSERT_TRUE(fitted.contains("rig"));
  ASSERT_EQ(fitted["rig"].get<std::string>().find("not taken"), std::string::npos) << fitted["rig"];
  const double d = declared["estimate"]["psnr_mean"].get<double>();
  const double u = off["estimate"]["psnr_mean"].get<double>();
  const double f = fitted["estimate"]["psnr_mean"].get<double>();
  std::cout << "[ figures  ] estimate " << d << " dB declared, " << u << " dB unfitted, " << f
            << " dB fitted\n";
  EXPECT_GT(f, u + 1.5);
  EXPECT_GT(f, d - 1.0);
  // `relume calibrate-rig` writes the calibration that evaluate used.
  ASSERT_EQ(RunCli({"calibrate-rig", "--dataset", (tmp / "depth_poses").string(), "--out",
                    (tmp / "rig.yaml").string()},
                   &err),
            0)
      << err;
  EXPECT_TRUE(io::LoadCalibration((tmp / "rig.yaml").string())
                  .tracked_from_color.isApprox(
                      io::LoadCalibration((tmp / "fitted" / "calib" / "camera.yaml").string())
                          .tracked_from_color,
                      1e-12));
  EXPECT_EQ(RunCli({"calibrate-rig", "--dataset", (tmp / "depth_poses").string(), "--out",
                    (tmp / "x.yaml").string(), "max_frame=3"},
                   &err),
            2);
  EXPECT_NE(err.find("unknown key 'max_frame'"), std::string::npos) << err;
  EXPECT_EQ(RunCli({"calibrate-rig", "--dataset", (tmp / "nothing").string(), "--out",
                    (tmp / "x.yaml").string()},
                   &err),
            2);
  EXPECT_NE(err.find((tmp / "nothing").string()), std::string::npos) << err;
  fs::remove(tmp / "depth_poses" / "groundtruth.txt");
  EXPECT_EQ(RunCli({"calibrate-rig", "--dataset", (tmp / "depth_poses").string(), "--out",
                    (tmp / "x.yaml").string()},
                   &err),
            2);
  EXPECT_NE(err.find("fewer than two frames with poses"), std::string::npos) << err;
  const core::CameraCalibration c =
      io::LoadCalibration((tmp / "fitted" / "calib" / "camera.yaml").string());
  ASSERT_TRUE(c.depth_camera) << "the depth maps are the tracked frame's";
  EXPECT_LT(c.tracked_from_color.translation().norm(), 0.05);
}

// A 7-Scenes-like log: the depth camera's poses, and a calibration that states a lens 10 % longer
// than the colour camera's (the sim's depth camera shares the colour lens, so the stated one is
// neither's). The fit finds the lens with the rig; the depth maps are the tracked frame's, seen
// through the fitted lens.
TEST(Evaluate, FitsTheColourLensOfALogWhoseCalibrationStatesAnotherLens) {
  const fs::path tmp = fs::temp_directory_path() / "relume_eval_focal";
  fs::remove_all(tmp);
  std::string err;
  std::vector<std::string> rig = {"depth_offset_m=0.025", "depth_offset_deg=1", "poses_of=depth"};
  std::vector<std::string> declare = rig;
  declare.push_back("report_depth_extrinsic=true");
  ASSERT_EQ(SimulateSmallSequence(tmp / "declared", 24, &err, declare), 0) << err;
  rig.push_back("stated_focal_scale=1.1");
  ASSERT_EQ(SimulateSmallSequence(tmp / "misstated", 24, &err, rig), 0) << err;
  const core::CameraCalibration truth =
      io::LoadCalibration((tmp / "declared" / "calib" / "camera.yaml").string());
  const core::CameraCalibration stated =
      io::LoadCalibration((tmp / "misstated" / "calib" / "camera.yaml").string());
  ASSERT_NEAR(stated.intrinsics.fx, 1.1 * truth.intrinsics.fx, 1e-9);
  auto evaluate = [&](const fs::path& dataset, const std::string& out, const std::string& fit) {
    return EvaluateSmallSequence(dataset, tmp / out, fit)["estimate"]["psnr_mean"].get<double>();
  };
  const double d = evaluate(tmp / "declared", "declared", "auto");
  const double u = evaluate(tmp / "misstated", "off", "off");
  const double f = evaluate(tmp / "misstated", "fitted", "auto");
  std::cout << "[ figures  ] estimate " << d << " dB declared, " << u << " dB as stated, " << f
            << " dB fitted\n";
  EXPECT_GT(f, u + 2.0);
  EXPECT_GT(f, d - 1.0);
  const core::CameraCalibration c =
      io::LoadCalibration((tmp / "fitted" / "calib" / "camera.yaml").string());
  EXPECT_NEAR(c.intrinsics.fx / truth.intrinsics.fx, 1.0, 0.01);
  EXPECT_EQ(c.intrinsics.cx, stated.intrinsics.cx);
  ASSERT_TRUE(c.depth_camera) << "the depth maps are the tracked frame's";
  EXPECT_EQ(c.depth_camera->intrinsics.fx, c.intrinsics.fx) << "seen through the fitted lens";
  EXPECT_EQ(RunCli({"simulate", "--scene",
                    std::string(RELUME_SOURCE_DIR) + "/launch/default_scene/scene.yaml", "--out",
                    (tmp / "x").string(), "stated_focal_scale=3"},
                   &err),
            2);
  EXPECT_NE(err.find("stated_focal_scale"), std::string::npos) << err;
}

// `memory_sweep` adds a learner of each family under each budget to the scored graph: each stays
// within its budget at every frame (its peak), a larger budget scores at least as well as a far
// smaller one, and the report lists and plots them beside the voxel volumes.
TEST(Evaluate, AMemorySweepScoresEachLearnerWithinItsBudget) {
  const fs::path tmp = fs::temp_directory_path() / "relume_eval_memory_sweep";
  fs::remove_all(tmp);
  std::string err;
  ASSERT_EQ(SimulateSmallSequence(tmp / "seq", 16, &err), 0) << err;
  ASSERT_EQ(RunCli({"evaluate", "--dataset", (tmp / "seq").string(), "--out",
                    (tmp / "out").string(), "voxel_mm=20,40", "memory_sweep=2,8"},
                   &err),
            0)
      << err;
  nlohmann::json r;
  std::ifstream(tmp / "out" / "report.json") >> r;
  std::map<std::string, double> psnr;
  for (const auto& b : r["baselines"]) {
    if (!b.contains("series")) continue;
    const double budget = b["memory_budget_mb"].get<double>();
    EXPECT_LE(b["peak_bytes"].get<double>(), budget * 1e6) << b["name"];
    EXPECT_LE(b["bytes"].get<double>(), b["peak_bytes"].get<double>()) << b["name"];
    ASSERT_TRUE(b["psnr_mean"].is_number()) << b["name"];
    psnr[b["name"].get<std::string>()] = b["psnr_mean"].get<double>();
  }
  ASSERT_EQ(psnr.size(), 4u) << "adaptive and constant bandwidth, at 2 and 8 MB";
  EXPECT_GE(psnr["adaptive_8mb"], psnr["adaptive_2mb"]);
  EXPECT_GE(psnr["constant_bandwidth_8mb"], psnr["constant_bandwidth_2mb"]);
  const std::string html = [&] {
    std::ifstream h(tmp / "out" / "report.html");
    return std::string(std::istreambuf_iterator<char>(h), {});
  }();
  EXPECT_NE(html.find("Accuracy against memory budget"), std::string::npos);
  std::ifstream gp(tmp / "out" / "plots.gp");
  const std::string script((std::istreambuf_iterator<char>(gp)), {});
  EXPECT_NE(script.find("'budgets.dat' index 1"), std::string::npos) << script;
}

// A log in the 7-Scenes layout (frame-NNNNNN.color.png, .depth.png, .pose.txt; no stamps) with no
// virtual objects, as a real camera's arrives: scored as the same frames in the TUM layout are,
// and AR said to be left out.
TEST(Evaluate, ScoresASevenScenesLayoutLogAsTheSameFramesInTheTumLayout) {
  const fs::path tmp = fs::temp_directory_path() / "relume_eval_7scenes";
  fs::remove_all(tmp);
  std::string err;
  ASSERT_EQ(SimulateSmallSequence(tmp / "tum", 12, &err), 0) << err;
  const fs::path seven = tmp / "seven";
  fs::create_directories(seven / "virtual");
  for (const char* dir : {"calib", "mesh", "eval"}) {
    fs::copy(tmp / "tum" / dir, seven / dir, fs::copy_options::recursive);
  }
  std::ofstream(seven / "virtual" / "objects.json") << "[]\n";
  const io::RgbdDataset tum = io::OpenRgbdDataset((tmp / "tum").string());
  ASSERT_EQ(tum.frames.size(), 12u);
  for (size_t i = 0; i < tum.frames.size(); ++i) {
    const io::DatasetFrame& f = tum.frames[i];
    char stem[32];
    std::snprintf(stem, sizeof stem, "frame-%06zu", i);
    fs::copy_file(f.color_path, seven / (std::string(stem) + ".color.png"));
    fs::copy_file(f.depth_path, seven / (std::string(stem) + ".depth.png"));
    ASSERT_TRUE(f.world_from_camera.has_value());
    std::ofstream pose(seven / (std::string(stem) + ".pose.txt"));
    pose.precision(17);
    const Eigen::Matrix4d M = f.world_from_camera->matrix();
    for (int r = 0; r < 4; ++r) {
      pose << M(r, 0) << " " << M(r, 1) << " " << M(r, 2) << " " << M(r, 3) << "\n";
    }
  }
  auto evaluate = [&](const fs::path& dataset, const std::string& out) {
    std::string e;
    EXPECT_EQ(RunCli({"evaluate", "--dataset", dataset.string(), "--out", (tmp / out).string(),
                      "voxel_mm=20", "ablation=false"},
                     &e),
              0)
        << e;
    nlohmann::json r;
    std::ifstream(tmp / out / "report.json") >> r;
    return r;
  };
  const nlohmann::json a = evaluate(tmp / "tum", "out_tum"), b = evaluate(seven, "out_seven");
  ASSERT_TRUE(a["estimate"]["psnr_mean"].is_number());
  ASSERT_TRUE(b["estimate"]["psnr_mean"].is_number());
  EXPECT_EQ(b["frames"]["learned"], 12);
  EXPECT_NEAR(b["estimate"]["psnr_mean"].get<double>(), a["estimate"]["psnr_mean"].get<double>(),
              1e-6);
  EXPECT_FALSE(b.contains("ar"));
  EXPECT_EQ(b["ar_left_out"], "virtual/objects.json lists no object");
}
}  // namespace
}  // namespace relume::cli

namespace relume::cli {
namespace {

std::vector<char> Bytes(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

// The shipped main job, lockstep, on one worker thread and then on two: the learned models and
// every AR frame come out byte for byte the same.
TEST(Determinism, TheDefaultJobGivesTheSameBytesOnOneAndTwoThreads) {
  const fs::path base = fs::temp_directory_path() / "relume_determinism";
  fs::remove_all(base);
  const std::string launch = std::string(RELUME_SOURCE_DIR) + "/launch/default.yaml";
  for (const char* threads : {"1", "2"}) {
    std::string err;
    ASSERT_EQ(RunCli({"run", launch, "out=" + (base / threads).string(), "frames=6",
                      "learn_frames=3", "spp=1", "--threads", threads, "--stats", "", "-q"},
                     &err),
              0)
        << err;
  }
  const auto models = Bytes(base / "1" / "models.bin");
  ASSERT_GT(models.size(), 1000u);
  EXPECT_TRUE(models == Bytes(base / "2" / "models.bin")) << "models.bin differs";
  int frames = 0;
  for (const auto& e : fs::directory_iterator(base / "1" / "ar")) {
    const auto a = Bytes(e.path());
    ASSERT_FALSE(a.empty());
    EXPECT_TRUE(a == Bytes(base / "2" / "ar" / e.path().filename())) << e.path().filename();
    ++frames;
  }
  EXPECT_EQ(frames, 6);  // three passed through before start_seq, three rendered
}

}  // namespace
}  // namespace relume::cli
