#include "nodes/sim_camera/sim_camera.h"

#include <cmath>

#include "lib/graph/node_registry.h"

namespace relume::nodes {
namespace {

Eigen::Isometry3d LookAlong(const Eigen::Vector3d& p, const Eigen::Vector3d& forward) {
  const Eigen::Vector3d z = forward.normalized();
  const Eigen::Vector3d x = z.cross(Eigen::Vector3d::UnitZ()).normalized();
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear().col(0) = x;
  T.linear().col(1) = z.cross(x);
  T.linear().col(2) = z;
  T.translation() = p;
  return T;
}

const SimCameraParams kDefaults;

}  // namespace

SimCamera::SimCamera(const graph::NodeConfig& config)
    : Node(config),
      scene_path_(DeclareRequiredParam<std::string>("scene", "", "scene file (YAML), world frame")),
      frames_(DeclareParam("frames", kDefaults.frames, "", "frames to render")),
      learn_frames_(DeclareParam("learn_frames", kDefaults.learn_frames, "",
                                 "frames of the outward-looking first phase")),
      rate_hz_(DeclareParam("rate_hz", kDefaults.rate_hz, "Hz", "frame rate of stamps and pacing")),
      orbit_radius_m_(DeclareParam("orbit_radius_m", kDefaults.orbit_radius_m, "m",
                                   "radius of the outward-looking circle")),
      inner_radius_m_(DeclareParam("inner_radius_m", kDefaults.inner_radius_m, "m",
                                   "radius of the inward-looking circle")),
      height_m_(DeclareParam("height_m", kDefaults.height_m, "m", "camera height")),
      frame_out_(DeclareOutput<msgs::RgbdFrame>("frame", "simulated colour and depth")),
      pose_out_(DeclareOutput<msgs::PoseStamped>("pose", "ground-truth pose per frame")) {
  const int w = DeclareParam("width", kDefaults.width, "px", "image width");
  const int h = DeclareParam("height", kDefaults.height, "px", "image height");
  const double f = DeclareParam("focal_px", kDefaults.focal_px, "px", "focal length");
  const double exposure =
      DeclareParam("exposure", core::CameraCalibration{}.exposure, "", "linear = code / exposure");
  render_.spp = DeclareParam("spp", render_.spp, "", "path samples per pixel");
  render_.max_bounces = DeclareParam("max_bounces", render_.max_bounces, "", "bounces per path");
  const auto target =
      DeclareParam("target_m", kDefaults.target_m, "m", "point the second phase looks at");
  if (frames_ < 1) ThrowParamError("frames", "must be >= 1");
  if (learn_frames_ < 0 || learn_frames_ > frames_) {
    ThrowParamError("learn_frames", "must be in [0, frames]");
  }
  if (w < 8 || h < 8) ThrowParamError(w < 8 ? "width" : "height", "must be >= 8");
  if (!(f > 0)) ThrowParamError("focal_px", "must be > 0");
  if (!(rate_hz_ > 0)) ThrowParamError("rate_hz", "must be > 0");
  if (!(exposure > 0)) ThrowParamError("exposure", "must be > 0");
  if (render_.spp < 1) ThrowParamError("spp", "must be >= 1");
  if (render_.max_bounces < 0) ThrowParamError("max_bounces", "must be >= 0");
  if (target.size() != 3) ThrowParamError("target_m", "needs 3 values");
  target_m_ = Eigen::Vector3d(target[0], target[1], target[2]);
  calibration_ = std::make_shared<core::CameraCalibration>();
  calibration_->source = "sim_camera";
  calibration_->intrinsics = {w, h, f, f, (w - 1) / 2.0, (h - 1) / 2.0, {}};
  calibration_->exposure = exposure;
}

void SimCamera::Start() {
  tracer_ = std::make_unique<render::SimPathTracer>(
      std::make_shared<const render::SimScene>(render::LoadSimScene(scene_path_)));
  rays_ = std::make_unique<geometry::PixelRayTable>(calibration_->intrinsics);
  t0_ = std::chrono::steady_clock::now();
}

Eigen::Isometry3d SimCamera::PoseAt(int64_t i) const {
  if (i < learn_frames_) {
    // Outwards, pitching up and down round the circle; the last third looks steeply up at the
    // ceiling over the middle of the room.
    const double s =
        static_cast<double>(i) / static_cast<double>(std::max<int64_t>(1, learn_frames_));
    const double a = 2 * M_PI * s;
    const bool up = s >= 2.0 / 3.0;
    const double pitch = up ? 0.9 : 0.45 * std::sin(6 * M_PI * s);
    const double yaw = up ? a + M_PI - 0.4 : a + 0.6;
    const Eigen::Vector3d p(orbit_radius_m_ * std::cos(a), orbit_radius_m_ * std::sin(a),
                            height_m_);
    const Eigen::Vector3d fwd(std::cos(pitch) * std::cos(yaw), std::cos(pitch) * std::sin(yaw),
                              std::sin(pitch));
    return LookAlong(p, fwd);
  }
  const int64_t n = std::max<int64_t>(1, frames_ - learn_frames_);
  const double s = static_cast<double>(i - learn_frames_) / static_cast<double>(n);
  const double a = 2 * M_PI * s + 0.3;
  const Eigen::Vector3d p(inner_radius_m_ * std::cos(a), inner_radius_m_ * std::sin(a),
                          height_m_ - 0.1 * std::sin(4 * M_PI * s));
  return LookAlong(p, target_m_ - p);
}

bool SimCamera::Tick() {
  if (index_ >= frames_) return false;
  const int64_t stamp_ns = static_cast<int64_t>(1e9 * static_cast<double>(index_) / rate_hz_);
  if (mode() == graph::RunMode::kRealtime && !SleepUntil(t0_ + std::chrono::nanoseconds(stamp_ns)))
    return false;
  const Eigen::Isometry3d T = PoseAt(index_);
  render::SimFrame f =
      tracer_->Render(*rays_, *calibration_, T, render_, static_cast<uint64_t>(index_));
  msgs::RgbdFrame frame;
  frame.header = {stamp_ns, static_cast<uint64_t>(index_), "camera"};
  frame.color_bgr8 = f.color_bgr8;
  frame.depth_raw = f.depth_raw;
  frame.calibration = calibration_;
  msgs::PoseStamped pose;
  pose.header = {stamp_ns, static_cast<uint64_t>(index_), "world"};
  pose.world_from_camera = T;
  ++index_;
  frame_out_.Publish(std::move(frame));
  pose_out_.Publish(std::move(pose));
  return true;
}

}  // namespace relume::nodes

RELUME_REGISTER_NODE(relume::nodes::SimCamera, "sim_camera",
                     "Simulated RGB-D camera: path-traced scene file with lamps and windows, "
                     "ground-truth poses")
