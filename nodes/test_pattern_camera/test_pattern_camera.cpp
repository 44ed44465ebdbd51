#include "nodes/test_pattern_camera/test_pattern_camera.h"

#include "lib/graph/node_registry.h"
#include "lib/io/test_pattern.h"

namespace relume::nodes {
namespace {
const TestPatternCameraParams kDefaults;
}  // namespace

TestPatternCamera::TestPatternCamera(const graph::NodeConfig& config)
    : Node(config),
      width_(DeclareParam("width", kDefaults.width, "px", "image width")),
      height_(DeclareParam("height", kDefaults.height, "px", "image height")),
      frames_(DeclareParam("frames", kDefaults.frames, "", "frames to emit; 0 = endless")),
      rate_hz_(DeclareParam("rate_hz", kDefaults.rate_hz, "Hz", "frame rate of stamps and pacing")),
      frame_out_(DeclareOutput<msgs::RgbdFrame>("frame", "synthetic colour and depth")),
      pose_out_(DeclareOutput<msgs::PoseStamped>("pose", "identity pose per frame")) {
  const double f = DeclareParam("focal_px", kDefaults.focal_px, "px", "focal length fx = fy");
  const double depth_scale = DeclareParam("depth_scale", core::CameraCalibration{}.depth_scale,
                                          "raw/m", "raw depth units per metre");
  if (width_ < 1 || width_ > 16384) ThrowParamError("width", "must be in [1, 16384]");
  if (height_ < 1 || height_ > 16384) ThrowParamError("height", "must be in [1, 16384]");
  if (frames_ < 0) ThrowParamError("frames", "must be >= 0");
  if (!(rate_hz_ > 0)) ThrowParamError("rate_hz", "must be > 0");
  if (!(f > 0)) ThrowParamError("focal_px", "must be > 0");
  if (!(depth_scale > 0)) ThrowParamError("depth_scale", "must be > 0");
  auto calib = std::make_shared<core::CameraCalibration>();
  calib->source = "test_pattern_camera";
  calib->intrinsics = {width_, height_, f, f, (width_ - 1) / 2.0, (height_ - 1) / 2.0, {}};
  calib->depth_scale = depth_scale;
  calibration_ = calib;
}

void TestPatternCamera::Start() {
  t0_ = std::chrono::steady_clock::now();
}

bool TestPatternCamera::Tick() {
  if (frames_ > 0 && index_ >= frames_) return false;
  const int64_t stamp_ns = static_cast<int64_t>(1e9 * static_cast<double>(index_) / rate_hz_);
  if (mode() == graph::RunMode::kRealtime) {
    if (!SleepUntil(t0_ + std::chrono::nanoseconds(stamp_ns))) return false;
  }
  io::TestPatternFrame pattern =
      io::MakeTestPattern(width_, height_, index_, calibration_->depth_scale);
  msgs::RgbdFrame frame;
  frame.header = {stamp_ns, static_cast<uint64_t>(index_), "camera"};
  frame.color_bgr8 = pattern.color_bgr8;
  frame.depth_raw = pattern.depth_raw;
  frame.calibration = calibration_;
  frame_out_.Publish(std::move(frame));
  msgs::PoseStamped pose;
  pose.header = {stamp_ns, static_cast<uint64_t>(index_), "world"};
  pose_out_.Publish(std::move(pose));
  ++index_;
  return true;
}

}  // namespace relume::nodes

RELUME_REGISTER_NODE(relume::nodes::TestPatternCamera, "test_pattern_camera",
                     "Synthetic RGB-D frames and identity poses; needs no hardware")
