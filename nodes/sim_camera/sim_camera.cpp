#include "nodes/sim_camera/sim_camera.h"

#include <cmath>
#include <fstream>
#include <stdexcept>

#include "lib/graph/node_registry.h"

namespace relume::nodes {
namespace {

const SimCameraParams kDefaults;

}  // namespace

SimCamera::SimCamera(const graph::NodeConfig& config)
    : Node(config),
      scene_path_(DeclareRequiredParam<std::string>("scene", "", "scene file (YAML), world frame")),
      rate_hz_(DeclareParam("rate_hz", kDefaults.rate_hz, "Hz", "frame rate of stamps and pacing")),
      frame_out_(DeclareOutput<msgs::RgbdFrame>("frame", "simulated colour and depth")),
      pose_out_(DeclareOutput<msgs::PoseStamped>("pose", "ground-truth pose per frame")) {
  auto& t = trajectory_;
  t.frames = DeclareParam("frames", t.frames, "", "frames to render");
  t.learn_frames =
      DeclareParam("learn_frames", t.learn_frames, "", "frames of the outward-looking first phase");
  t.orbit_radius_m =
      DeclareParam("orbit_radius_m", t.orbit_radius_m, "m", "radius of the outward-looking circle");
  t.inner_radius_m =
      DeclareParam("inner_radius_m", t.inner_radius_m, "m", "radius of the inward-looking circle");
  t.height_m = DeclareParam("height_m", t.height_m, "m", "camera height");
  t.pace_swing = DeclareParam("pace_swing", t.pace_swing, "",
                              "the camera's speed swings between 1 -/+ this times its mean, as a "
                              "hand-held camera's does; 0 = even");
  t.pace_period_frames =
      DeclareParam("pace_period_frames", t.pace_period_frames, "frames", "period of that swing");
  const render::SimImage image;
  const int w = DeclareParam("width", image.width, "px", "image width");
  const int h = DeclareParam("height", image.height, "px", "image height");
  const double f = DeclareParam("focal_px", image.focal_px, "px", "focal length");
  const double exposure =
      DeclareParam("exposure", core::CameraCalibration{}.exposure, "", "linear = code / exposure");
  render_.spp = DeclareParam("spp", render_.spp, "", "path samples per pixel");
  render_.max_bounces = DeclareParam("max_bounces", render_.max_bounces, "", "bounces per path");
  shutter_s_ = DeclareParam("shutter_s", kDefaults.shutter_s, "s",
                            "exposure time the camera moves through (motion blur), centred on the "
                            "frame's stamp; 0 = a still instant");
  const auto target =
      DeclareParam("target_m", std::vector<double>(t.target_m.data(), t.target_m.data() + 3), "m",
                   "point the second phase looks at");
  if (t.frames < 1) ThrowParamError("frames", "must be >= 1");
  if (t.learn_frames < 0 || t.learn_frames > t.frames) {
    ThrowParamError("learn_frames", "must be in [0, frames]");
  }
  if (!(t.pace_swing >= 0 && t.pace_swing < 1)) ThrowParamError("pace_swing", "must be in [0, 1)");
  if (!(t.pace_period_frames >= 1)) ThrowParamError("pace_period_frames", "must be >= 1");
  if (w < 8 || h < 8) ThrowParamError(w < 8 ? "width" : "height", "must be >= 8");
  if (!(f > 0)) ThrowParamError("focal_px", "must be > 0");
  if (!(rate_hz_ > 0)) ThrowParamError("rate_hz", "must be > 0");
  if (!(exposure > 0)) ThrowParamError("exposure", "must be > 0");
  if (render_.spp < 1) ThrowParamError("spp", "must be >= 1");
  if (render_.max_bounces < 0) ThrowParamError("max_bounces", "must be >= 0");
  if (!(shutter_s_ >= 0 && shutter_s_ <= 1 / rate_hz_)) {
    ThrowParamError("shutter_s", "must be in [0, 1 / rate_hz] (a frame's interval)");
  }
  if (target.size() != 3) ThrowParamError("target_m", "needs 3 values");
  t.target_m = Eigen::Vector3d(target[0], target[1], target[2]);
  calibration_ = std::make_shared<core::CameraCalibration>();
  calibration_->source = "sim_camera";
  calibration_->intrinsics = {w, h, f, f, (w - 1) / 2.0, (h - 1) / 2.0, {}};
  calibration_->exposure = exposure;

  // Real-camera effects (lib/render/camera_effects.h), all off by default.
  render::CameraEffectsParams e;
  e.ae_rate = DeclareParam("ae_rate", e.ae_rate, "", "auto exposure: share of the step per frame");
  e.ae_target = DeclareParam("ae_target", e.ae_target, "", "auto exposure: mean level aimed for");
  e.wb_drift = DeclareParam("wb_drift", e.wb_drift, "", "white balance: red/blue swing");
  e.wb_period_frames =
      DeclareParam("wb_period_frames", e.wb_period_frames, "frames", "white balance: its period");
  e.depth_offset_m =
      DeclareParam("depth_offset_m", e.depth_offset_m, "m", "depth camera offset along x");
  e.depth_offset_deg =
      DeclareParam("depth_offset_deg", e.depth_offset_deg, "deg", "depth camera turn about y");
  e.depth_delay_s = DeclareParam("depth_delay_s", e.depth_delay_s, "s", "depth after colour");
  e.depth_noise = DeclareParam("depth_noise", e.depth_noise, "1/m", "depth sigma / z^2");
  e.depth_step = DeclareParam("depth_step", e.depth_step, "1/m", "depth quantum / z^2");
  e.edge_hole_m =
      DeclareParam("edge_hole_m", e.edge_hole_m, "m", "no depth beside larger jumps; 0 = off");
  e.dark_hole_level = DeclareParam("dark_hole_level", e.dark_hole_level, "",
                                   "half the depth lost below this radiance; 0 = off");
  e.pose_drift_m = DeclareParam("pose_drift_m", e.pose_drift_m, "m", "pose random walk per frame");
  e.pose_drift_deg =
      DeclareParam("pose_drift_deg", e.pose_drift_deg, "deg", "pose random walk per frame");
  e.pose_jitter_m = DeclareParam("pose_jitter_m", e.pose_jitter_m, "m", "pose white noise");
  e.pose_jitter_deg = DeclareParam("pose_jitter_deg", e.pose_jitter_deg, "deg", "pose white noise");
  e.vignetting = DeclareParam("vignetting", e.vignetting, "",
                              "light lost at the image corners (1 - rho^2 falloff); 0 = off");
  e.jpeg_quality = DeclareParam("jpeg_quality", e.jpeg_quality, "", "JPEG colour; 0 = lossless");
  truth_path_ = DeclareParam("effects_truth", std::string(), "",
                             "JSON file of each frame's true gain and pose error ('' = none)");
  report_exposure_ = DeclareParam("report_exposure", SimCameraParams{}.report_exposure, "",
                                  "stamp each frame's exposure, as a UVC webcam reports it (10 ms "
                                  "times the auto-exposure gain); false: none, as a Kinect");
  report_depth_extrinsic_ =
      DeclareParam("report_depth_extrinsic", SimCameraParams{}.report_depth_extrinsic, "",
                   "the calibration gives the depth camera's pose (color_from_depth), as a "
                   "calibrated rig's does; false: depth is declared registered to colour");
  // Without exposure or white-balance effects the simulated camera holds its exposure, and says so.
  calibration_->exposure_fixed = e.ae_rate == 0 && e.wb_drift == 0;
  try {
    effects_ = std::make_unique<render::CameraEffects>(e);
  } catch (const std::invalid_argument& err) {
    const std::string what = err.what();
    const size_t colon = what.find(':');
    ThrowParamError(what.substr(0, colon), what.substr(colon + 2));
  }
  if (report_depth_extrinsic_) {
    calibration_->depth_camera =
        core::DepthCamera{calibration_->intrinsics, effects_->ColorFromDepth()};
  }
}

void SimCamera::Start() {
  tracer_ = std::make_unique<render::SimPathTracer>(
      std::make_shared<const render::SimScene>(render::LoadSimScene(scene_path_)));
  rays_ = std::make_unique<geometry::PixelRayTable>(calibration_->intrinsics);
  t0_ = std::chrono::steady_clock::now();
}

Eigen::Isometry3d SimCamera::PoseAt(double i) const {
  return trajectory_.PoseAt(i);
}

bool SimCamera::Tick() {
  if (index_ >= trajectory_.frames) return false;
  const int64_t stamp_ns = static_cast<int64_t>(1e9 * static_cast<double>(index_) / rate_hz_);
  if (mode() == graph::RunMode::kRealtime && !SleepUntil(t0_ + std::chrono::nanoseconds(stamp_ns)))
    return false;
  const Eigen::Isometry3d T = PoseAt(static_cast<double>(index_));
  std::vector<Eigen::Isometry3d> shutter;
  if (shutter_s_ > 0) {
    constexpr int n = SimCameraParams::kShutterInstants;
    for (int k = 0; k < n; ++k) {
      const double t_s = ((k + 0.5) / n - 0.5) * shutter_s_;
      shutter.push_back(PoseAt(static_cast<double>(index_) + t_s * rate_hz_));
    }
  }
  render::SimFrame f =
      tracer_->Render(*rays_, *calibration_, T, render_, static_cast<uint64_t>(index_), shutter);
  render::CameraEffectsTruth truth;
  if (effects_->any_colour()) {
    truth.gain_rgb = effects_->NextGain(f.radiance_bgr, calibration_->exposure, index_);
    f.color_bgr8 = effects_->Encode(f.radiance_bgr, *calibration_, truth.gain_rgb);
  }
  if (effects_->any_depth()) {
    const double later = static_cast<double>(index_) + effects_->params().depth_delay_s * rate_hz_;
    truth.color_from_depth = effects_->ColorFromDepth();
    f.depth_raw = effects_->Depth(tracer_->embree(), *rays_, *calibration_,
                                  PoseAt(later) * truth.color_from_depth, f.radiance_bgr, index_);
  }
  msgs::RgbdFrame frame;
  frame.header = {stamp_ns, static_cast<uint64_t>(index_), "camera"};
  frame.color_bgr8 = f.color_bgr8;
  frame.depth_raw = f.depth_raw;
  if (!f.depth_raw.empty() && effects_->params().depth_delay_s != 0) {
    frame.depth_stamp_ns =
        stamp_ns + static_cast<int64_t>(std::llround(effects_->params().depth_delay_s * 1e9));
  }
  frame.calibration = calibration_;
  // The white balance leaves green alone: its gain is the exposure's.
  constexpr double kExposureAtUnitGainS = 0.01;
  if (report_exposure_) frame.exposure_s = kExposureAtUnitGainS * truth.gain_rgb[1];
  msgs::PoseStamped pose;
  pose.header = {stamp_ns, static_cast<uint64_t>(index_), "world"};
  pose.world_from_camera = effects_->any_pose() ? effects_->NextReportedPose(T) : T;
  if (!truth_path_.empty()) {
    const Eigen::Isometry3d err = T.inverse() * pose.world_from_camera;
    truth_.push_back(
        {{"seq", index_},
         {"gain_rgb", {truth.gain_rgb[0], truth.gain_rgb[1], truth.gain_rgb[2]}},
         {"pose_error_m", (pose.world_from_camera.translation() - T.translation()).norm()},
         {"pose_error_deg", Eigen::AngleAxisd(err.linear()).angle() * 180 / M_PI}});
  }
  ++index_;
  frame_out_.Publish(std::move(frame));
  pose_out_.Publish(std::move(pose));
  return true;
}

void SimCamera::OnEndOfStream() {
  if (truth_path_.empty()) return;
  std::ofstream out(truth_path_);
  out << nlohmann::json{{"frames", truth_}}.dump(1) << "\n";
  if (!out) throw std::runtime_error(truth_path_ + ": cannot write the effects' truth");
}

}  // namespace relume::nodes

RELUME_REGISTER_NODE(relume::nodes::SimCamera, "sim_camera",
                     "Simulated RGB-D camera: path-traced scene file with lamps and windows, "
                     "ground-truth poses")
