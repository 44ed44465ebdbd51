#include "apps/relume/simulate.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <stdexcept>

#include <nlohmann/json.hpp>

#include "apps/relume/cli_input.h"
#include "apps/relume/run_launch.h"
#include "lib/geometry/mesh_io.h"
#include "lib/geometry/pixel_rays.h"
#include "lib/io/calibration_io.h"
#include "lib/io/image_file.h"
#include "lib/io/rgbd_dataset.h"
#include "lib/render/camera_effects.h"
#include "lib/render/sim_path_tracer.h"
#include "lib/render/sim_scene.h"
#include "lib/render/sim_trajectory.h"

namespace relume::cli {
namespace {

namespace fs = std::filesystem;

struct SimulateOptions {
  int views = 8;      // held-out views
  int view_spp = 64;  // path samples per pixel of their ground truth
  // Whose poses the log gives: the colour camera's, or the depth camera's (as KinectFusion and
  // 7-Scenes logs do; the calibration then places the colour camera on the rig only where
  // report_depth_extrinsic tells the rig).
  bool poses_of_depth = false;
  // The calibration states the colour lens's focal lengths this many times the true ones, as a
  // log that states another lens's matrix for its colour camera does (7-Scenes states the depth
  // camera's 585 px). A depth camera the calibration places keeps its true lens.
  double stated_focal_scale = 1;
  // Whether views.json gives each view its stamp (as a log whose held-out frames are frames of
  // its stream does); without, a scorer can only predict a view's exposure from the whole log's.
  bool view_stamps = true;
  // Each view turned this far off the recorded trajectory about its own vertical axis (to the
  // left and right in turn), as a held-out sequence of its own is: the surfaces it sees then lie
  // elsewhere in its image than in the frames that saw them. 0: on the trajectory.
  double view_turn_deg = 0;
  std::map<std::string, std::string> camera;  // sim_camera parameters, as written
};

SimulateOptions ParseOptions(const std::vector<std::string>& words) {
  SimulateOptions o;
  for (const std::string& w : words) {
    const size_t eq = w.find('=');
    if (eq == std::string::npos || eq == 0) throw InputError("expected key=value, got '" + w + "'");
    const std::string k = w.substr(0, eq), v = w.substr(eq + 1);
    if (k == "views") {
      o.views = static_cast<int>(ParseNumber(k, v));
    } else if (k == "view_spp") {
      o.view_spp = static_cast<int>(ParseNumber(k, v));
    } else if (k == "poses_of") {
      if (v != "color" && v != "depth") {
        throw InputError("bad value for 'poses_of': '" + v + "' (color or depth)");
      }
      o.poses_of_depth = v == "depth";
    } else if (k == "stated_focal_scale") {
      o.stated_focal_scale = ParseNumber(k, v);
      if (!(o.stated_focal_scale >= 0.5 && o.stated_focal_scale <= 2)) {
        throw InputError("bad value for 'stated_focal_scale': '" + v + "' (0.5 to 2)");
      }
    } else if (k == "view_stamps") {
      if (v != "true" && v != "false") {
        throw InputError("bad value for 'view_stamps': '" + v + "' (true or false)");
      }
      o.view_stamps = v == "true";
    } else if (k == "view_turn_deg") {
      o.view_turn_deg = ParseNumber(k, v);
      if (!(std::abs(o.view_turn_deg) <= 45)) {
        throw InputError("bad value for 'view_turn_deg': '" + v + "' (-45 to 45)");
      }
    } else if (k == "scene" || k == "effects_truth") {
      throw InputError("'" + k + "' is set by relume simulate itself");
    } else {
      o.camera[k] = v;  // sim_camera checks its own parameters, by name
    }
  }
  if (o.views < 1 || o.view_spp < 1) throw InputError("views and view_spp must be >= 1");
  return o;
}

// A sim_camera parameter as the node will read it: the value given, or its default.
double CameraParam(const SimulateOptions& o, const char* key, double fallback) {
  const auto it = o.camera.find(key);
  return it == o.camera.end() ? fallback : ParseNumber(key, it->second);
}

// The trajectory the sim_camera node will follow, from the same parameters.
render::SimTrajectory Trajectory(const SimulateOptions& o) {
  render::SimTrajectory t;
  auto num = [&](const char* k, double fallback) { return CameraParam(o, k, fallback); };
  t.frames = static_cast<int64_t>(num("frames", static_cast<double>(t.frames)));
  t.learn_frames = static_cast<int64_t>(num("learn_frames", static_cast<double>(t.learn_frames)));
  t.orbit_radius_m = num("orbit_radius_m", t.orbit_radius_m);
  t.inner_radius_m = num("inner_radius_m", t.inner_radius_m);
  t.height_m = num("height_m", t.height_m);
  t.pace_swing = num("pace_swing", t.pace_swing);
  t.pace_period_frames = num("pace_period_frames", t.pace_period_frames);
  if (o.camera.count("target_m")) throw InputError("target_m: not supported by relume simulate");
  return t;
}

std::string LaunchFile(const std::string& scene, const std::string& out, const SimulateOptions& o) {
  std::string params =
      "{scene: \"" + scene + "\", effects_truth: \"" + out + "/effects_truth.json\"";
  for (const auto& [k, v] : o.camera) params += ", " + k + ": " + v;
  params += "}";
  return "# Written by relume simulate: the sim camera's sequence, recorded.\n"
         "mode: lockstep\nnodes:\n"
         "  - type: sim_camera\n    name: camera\n    params: " +
         params + "\n  - type: recorder\n    name: recorder\n    params: {out: \"" + out + "\"}\n";
}

// The sim_camera's depth camera in its colour camera's frame, from the same parameters.
Eigen::Isometry3d ColorFromDepth(const SimulateOptions& o) {
  render::CameraEffectsParams e;
  e.depth_offset_m = CameraParam(o, "depth_offset_m", e.depth_offset_m);
  e.depth_offset_deg = CameraParam(o, "depth_offset_deg", e.depth_offset_deg);
  return render::CameraEffects(e).ColorFromDepth();
}

// The pose a held-out view is logged with, exact: the colour camera's or the depth camera's.
Eigen::Isometry3d LoggedViewPose(const SimulateOptions& o,
                                 const Eigen::Isometry3d& world_from_color) {
  return o.poses_of_depth ? world_from_color * ColorFromDepth(o) : world_from_color;
}

// The recorded log moved to the depth camera's poses (the graph's are the colour camera's), and
// its calibration placing the colour camera on the rig where it places the depth camera.
void LogDepthPoses(const fs::path& out, const SimulateOptions& o) {
  const Eigen::Isometry3d color_from_depth = ColorFromDepth(o);
  const fs::path gt = out / "groundtruth.txt";
  std::string text =
      "# camera-to-world of the depth camera, optical axes\n# timestamp tx ty tz qx qy qz qw\n";
  for (const io::StampedPose& p : io::ReadTumTrajectory(gt.string())) {
    text += io::FormatTumPose(p.stamp_ns, p.world_from_camera * color_from_depth) + "\n";
  }
  std::ofstream(gt) << text;
  const fs::path calib_path = out / "calib" / "camera.yaml";
  core::CameraCalibration calib = io::LoadCalibration(calib_path.string());
  if (calib.depth_camera) {
    calib.tracked_from_color = calib.depth_camera->color_from_depth.inverse();
    io::SaveCalibration(calib, calib_path.string());
  }
}

// The recorded calibration's colour lens misstated by stated_focal_scale.
void MisstateFocal(const fs::path& out, const SimulateOptions& o) {
  const fs::path calib_path = out / "calib" / "camera.yaml";
  core::CameraCalibration calib = io::LoadCalibration(calib_path.string());
  calib.intrinsics.fx *= o.stated_focal_scale;
  calib.intrinsics.fy *= o.stated_focal_scale;
  io::SaveCalibration(calib, calib_path.string());
}

// The sim camera's colour gain (RGB, exposure times white balance) of each recorded frame, as
// effects_truth.json records it: a held-out frame of a camera under auto exposure is recorded at
// the gain its camera had then, as a real log's are. Empty where the file is absent.
std::vector<Eigen::Vector3d> TrueGains(const fs::path& out) {
  const fs::path path = out / "effects_truth.json";
  std::ifstream in(path);
  if (!in) return {};
  std::vector<Eigen::Vector3d> gains;
  try {
    const nlohmann::json j = nlohmann::json::parse(in);
    for (const auto& f : j.at("frames")) {
      const auto& g = f.at("gain_rgb");
      gains.emplace_back(g.at(0).get<double>(), g.at(1).get<double>(), g.at(2).get<double>());
    }
  } catch (const nlohmann::json::exception& e) {
    throw std::runtime_error(path.string() + ": cannot read the frames' gain_rgb: " + e.what());
  }
  return gains;
}

// values (one per recorded frame, in order) at fractional frame i, linearly; `fallback` where
// there are none.
template <class T>
T AtFrame(const std::vector<T>& values, double i, const T& fallback) {
  if (values.empty()) return fallback;
  const double f = std::clamp(i, 0.0, static_cast<double>(values.size() - 1));
  const size_t a = static_cast<size_t>(std::floor(f));
  const size_t b = std::min(a + 1, values.size() - 1);
  const double w = f - static_cast<double>(a);
  return (1 - w) * values[a] + w * values[b];
}

// Held-out views spread over the whole sequence, each at the camera's gain when it was taken and
// through its vignetting.
void WriteViews(const std::string& scene_path, const fs::path& out, const SimulateOptions& o) {
  const render::SimTrajectory t = Trajectory(o);
  auto num = [&](const char* k, double fallback) { return CameraParam(o, k, fallback); };
  core::CameraCalibration calib;
  const render::SimImage d;
  const int w = static_cast<int>(num("width", d.width));
  const int h = static_cast<int>(num("height", d.height));
  const double f = num("focal_px", d.focal_px);
  calib.intrinsics = {w, h, f, f, (w - 1) / 2.0, (h - 1) / 2.0, {}};
  calib.exposure = num("exposure", 1.0);
  auto scene = std::make_shared<const render::SimScene>(render::LoadSimScene(scene_path));
  geometry::SaveMeshPly(scene->mesh, (out / "mesh" / "scene.ply").string());
  const render::SimPathTracer tracer(scene);
  const geometry::PixelRayTable rays(calib.intrinsics);
  render::SimRenderParams rp;
  rp.spp = o.view_spp;
  rp.seed = 977;  // not the recorded frames' stream
  std::vector<double> stamps_s;
  for (const io::StampedPose& p : io::ReadTumTrajectory((out / "groundtruth.txt").string())) {
    stamps_s.push_back(1e-9 * static_cast<double>(p.stamp_ns));
  }
  const std::vector<Eigen::Vector3d> gains = TrueGains(out);
  nlohmann::json list = nlohmann::json::array();
  for (int k = 0; k < o.views; ++k) {
    const double i = (k + 0.5) * static_cast<double>(t.frames) / o.views;
    const double turn_rad = (k % 2 ? -1 : 1) * o.view_turn_deg * M_PI / 180;
    const Eigen::Isometry3d T = t.PoseAt(i) * Eigen::AngleAxisd(turn_rad, Eigen::Vector3d::UnitY());
    render::SimFrame frame = tracer.Render(rays, calib, T, rp, 1000000 + k);
    const Eigen::Vector3d g = AtFrame(gains, i, Eigen::Vector3d(Eigen::Vector3d::Ones()));
    if (g != Eigen::Vector3d::Ones()) {
      cv::multiply(frame.radiance_bgr, cv::Scalar(g.z(), g.y(), g.x()), frame.radiance_bgr);
    }
    // Through the camera's lens, as its frames are.
    render::ApplyVignetting(num("vignetting", 0), calib.intrinsics, &frame.radiance_bgr);
    char name[32];
    std::snprintf(name, sizeof(name), "view%02d", k);
    io::WriteImage((out / "eval" / (std::string(name) + "_real_linear.exr")).string(),
                   frame.radiance_bgr);
    nlohmann::json pose = nlohmann::json::array();
    const Eigen::Matrix4d M = LoggedViewPose(o, T).matrix();
    for (int r = 0; r < 4; ++r) pose.push_back({M(r, 0), M(r, 1), M(r, 2), M(r, 3)});
    nlohmann::json view = {{"name", name}, {"pose", pose}, {"frame", i}};
    if (o.view_stamps) view["stamp"] = AtFrame(stamps_s, i, 0.0);
    list.push_back(view);
  }
  const fs::path views = out / "eval" / "views.json";
  std::ofstream list_file(views);
  list_file << list.dump(1) << "\n";
  if (!list_file) throw std::runtime_error(views.string() + ": cannot write the view list");
}

int Run(const std::string& scene, const std::string& out_dir,
        const std::vector<std::string>& words) {
  const SimulateOptions o = ParseOptions(words);
  const std::string scene_abs = fs::weakly_canonical(fs::absolute(scene)).string();
  if (!fs::exists(scene_abs)) throw InputError(scene_abs + ": no such scene file");
  const fs::path out = fs::weakly_canonical(fs::absolute(out_dir));
  fs::create_directories(out / "mesh");
  fs::create_directories(out / "eval");
  const fs::path launch = out / "simulate.launch.yaml";
  {
    std::ofstream f(launch);
    f << LaunchFile(scene_abs, out.string(), o);
    if (!f) throw InputError(launch.string() + ": cannot write the launch file");
  }
  const int rc = RunLaunch(launch.string(), {}, "", 10.0, true);
  if (rc != 0) return rc;
  if (o.poses_of_depth) LogDepthPoses(out, o);
  if (o.stated_focal_scale != 1) MisstateFocal(out, o);
  WriteViews(scene_abs, out, o);
  std::cout << "relume simulate: " << Trajectory(o).frames << " frames and " << o.views
            << " held-out views in " << out.string() << "\n";
  return 0;
}

}  // namespace

int Simulate(const std::string& scene, const std::string& out,
             const std::vector<std::string>& overrides) {
  try {
    return Run(scene, out, overrides);
  } catch (const InputError& e) {
    std::cerr << "relume simulate: error: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "relume simulate: error: " << e.what() << "\n";
    return 1;
  }
}

}  // namespace relume::cli
