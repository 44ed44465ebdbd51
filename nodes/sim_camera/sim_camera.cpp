#include "nodes/sim_camera/sim_camera.h"

#include <cmath>

#include "lib/geometry/mesh_io.h"
#include "lib/graph/node_registry.h"

namespace relume::nodes {

SimCamera::SimCamera(const graph::NodeConfig& config)
    : Node(config),
      mesh_path_(DeclareRequiredParam<std::string>("mesh", "", "scene mesh, world frame")),
      frames_(DeclareParam<int64_t>("frames", 60, "", "frames to render")),
      rate_hz_(DeclareParam<double>("rate_hz", 30.0, "Hz", "frame rate of stamps and pacing")),
      orbit_radius_m_(
          DeclareParam<double>("orbit_radius_m", 0.9, "m", "radius of the camera's circle")),
      height_m_(DeclareParam<double>("height_m", 1.4, "m", "camera height")),
      frame_out_(DeclareOutput<msgs::RgbdFrame>("frame", "simulated colour and depth")),
      pose_out_(DeclareOutput<msgs::PoseStamped>("pose", "ground-truth pose per frame")) {
  const int w = DeclareParam<int>("width", 320, "px", "image width");
  const int h = DeclareParam<int>("height", 240, "px", "image height");
  const double f = DeclareParam<double>("focal_px", 260.0, "px", "focal length");
  const double exposure = DeclareParam<double>("exposure", 1.0, "", "linear = code / exposure");
  if (frames_ < 1) ThrowParamError("frames", "must be >= 1");
  if (w < 8 || h < 8) ThrowParamError(w < 8 ? "width" : "height", "must be >= 8");
  if (!(f > 0)) ThrowParamError("focal_px", "must be > 0");
  if (!(rate_hz_ > 0)) ThrowParamError("rate_hz", "must be > 0");
  if (!(exposure > 0)) ThrowParamError("exposure", "must be > 0");
  calibration_ = std::make_shared<io::CameraCalibration>();
  calibration_->source = "sim_camera";
  calibration_->intrinsics = {w, h, f, f, (w - 1) / 2.0, (h - 1) / 2.0, {}};
  calibration_->exposure = exposure;
}

void SimCamera::Start() {
  scene_ = geometry::LoadMeshScene(mesh_path_);
  rays_ = std::make_unique<geometry::PixelRayTable>(calibration_->intrinsics);
  t0_ = std::chrono::steady_clock::now();
}

bool SimCamera::Tick() {
  if (index_ >= frames_) return false;
  const int64_t stamp_ns = static_cast<int64_t>(1e9 * static_cast<double>(index_) / rate_hz_);
  if (mode() == graph::RunMode::kRealtime && !SleepUntil(t0_ + std::chrono::nanoseconds(stamp_ns)))
    return false;
  // Once round the circle, looking outwards and a little down, so the walls, floor and
  // furniture all pass through the view.
  const double a = 2 * M_PI * static_cast<double>(index_) / static_cast<double>(frames_);
  const Eigen::Vector3d p(orbit_radius_m_ * std::cos(a), orbit_radius_m_ * std::sin(a), height_m_);
  const Eigen::Vector3d forward(std::cos(a + 0.6) * 0.9, std::sin(a + 0.6) * 0.9, -0.42);
  const Eigen::Vector3d z = forward.normalized();
  const Eigen::Vector3d x = z.cross(Eigen::Vector3d::UnitZ()).normalized();
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear().col(0) = x;
  T.linear().col(1) = z.cross(x);
  T.linear().col(2) = z;
  T.translation() = p;
  render::SimFrame f = render::RenderSimFrame(*scene_, *rays_, *calibration_, lamp_, T);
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
                     "Simulated RGB-D camera in a lamp-lit mesh, with ground-truth poses")
