#include "nodes/v4l2_camera/v4l2_camera.h"

#include <iostream>

#include "lib/graph/node_registry.h"
#include "lib/io/calibration_io.h"

namespace relume::nodes {
namespace {
const V4l2CameraParams kDefaults;
}  // namespace

V4l2Camera::V4l2Camera(const graph::NodeConfig& config)
    : Node(config),
      depth_device_(
          DeclareParam("depth_device", kDefaults.depth_device, "", "Z16 depth device; '' = none")),
      calibration_path_(DeclareParam("calibration", kDefaults.calibration, "",
                                     "calibration file; '' = a nominal 60-degree pinhole")),
      depth_scale_(
          DeclareParam("depth_scale", kDefaults.depth_scale, "raw/m", "Z16 units per metre")),
      frames_(DeclareParam("frames", kDefaults.frames, "", "frames to capture; 0 = endless")),
      frame_out_(DeclareOutput<msgs::RgbdFrame>("frame", "captured frames")) {
  auto& c = color_config_;
  c.device = DeclareParam("device", c.device, "", "colour device");
  c.width = DeclareParam("width", c.width, "px", "image width");
  c.height = DeclareParam("height", c.height, "px", "image height");
  c.fps = DeclareParam("fps", c.fps, "Hz", "frame rate");
  c.pixel_format = DeclareParam("pixel_format", c.pixel_format, "", "'auto', 'YUYV' or 'MJPG'");
  c.timeout_s =
      DeclareParam("timeout_s", c.timeout_s, "s", "a stall longer than this fails the graph");
  c.auto_exposure = DeclareParam("auto_exposure", c.auto_exposure, "",
                                 "false: manual exposure, held (learning assumes it)");
  c.exposure_100us = DeclareParam("exposure_100us", c.exposure_100us, "100us",
                                  "manual exposure; -1 = as the device has it");
  c.auto_white_balance =
      DeclareParam("auto_white_balance", c.auto_white_balance, "", "false: white balance held");
  c.white_balance_k = DeclareParam("white_balance_k", c.white_balance_k, "K",
                                   "white-balance temperature; -1 = as the device has it");
  if (c.exposure_100us < -1) ThrowParamError("exposure_100us", "must be >= 0, or -1");
  if (c.white_balance_k < -1) ThrowParamError("white_balance_k", "must be >= 0, or -1");
  const auto& pf = color_config_.pixel_format;
  if (pf != "auto" && pf != "YUYV" && pf != "MJPG") {
    ThrowParamError("pixel_format", "must be 'auto', 'YUYV' or 'MJPG', got '" + pf + "'");
  }
  if (color_config_.width < 1) ThrowParamError("width", "must be >= 1");
  if (color_config_.height < 1) ThrowParamError("height", "must be >= 1");
  if (!(color_config_.fps > 0)) ThrowParamError("fps", "must be > 0");
  if (!(color_config_.timeout_s > 0)) ThrowParamError("timeout_s", "must be > 0");
  if (!(depth_scale_ > 0)) ThrowParamError("depth_scale", "must be > 0");
  if (frames_ < 0) ThrowParamError("frames", "must be >= 0");
}

void V4l2Camera::Start() {
  color_ = std::make_unique<io::V4l2Capture>(color_config_);
  if (!depth_device_.empty()) {
    io::V4l2Config d = color_config_;
    d.device = depth_device_;
    d.depth = true;
    d.pixel_format = "auto";
    depth_ = std::make_unique<io::V4l2Capture>(d);
  }
  core::CameraCalibration calib =
      io::CalibrationForStream(calibration_path_, color_->width(), color_->height(), depth_scale_);
  const io::V4l2Controls& k = color_->controls();
  for (const std::string& note : k.notes)
    std::cerr << "relume: " << Context() << ": " << note << "\n";
  // Held by the device, the codes of a surface stay put: the learner need not fit a gain.
  calib.exposure_fixed = calib.exposure_fixed || (k.exposure_held && k.white_balance_held);
  std::cerr << "relume: " << Context() << ": exposure "
            << (k.exposure_held ? "held" : "automatic or unknown") << ", white balance "
            << (k.white_balance_held ? "held" : "automatic or unknown");
  if (k.exposure_s > 0) std::cerr << ", " << k.exposure_s * 1e3 << " ms";
  std::cerr << "\n";
  calibration_ = std::make_shared<const core::CameraCalibration>(std::move(calib));
}

bool V4l2Camera::Tick() {
  if (frames_ > 0 && static_cast<int64_t>(seq_) >= frames_) return false;
  io::V4l2Capture::Frame color = color_->Grab();
  msgs::RgbdFrame frame;
  frame.header = {color.stamp_ns, seq_++, "camera"};
  frame.color_bgr8 = color.image;
  if (depth_) frame.depth_raw = depth_->Grab().image;
  frame.calibration = calibration_;
  frame.exposure_s = color.exposure_s;
  frame_out_.Publish(std::move(frame));
  return true;
}

}  // namespace relume::nodes

RELUME_REGISTER_NODE(relume::nodes::V4l2Camera, "v4l2_camera",
                     "Live capture from a V4L2 device: YUYV or MJPEG colour, optional Z16 depth")
