#include "nodes/v4l2_camera/v4l2_camera.h"

#include "lib/graph/node_registry.h"
#include "lib/io/calibration_io.h"

namespace relume::nodes {

V4l2Camera::V4l2Camera(const graph::NodeConfig& config)
    : Node(config),
      depth_device_(
          DeclareParam<std::string>("depth_device", "", "", "Z16 depth device; '' = none")),
      calibration_path_(DeclareParam<std::string>("calibration", "", "",
                                                  "calibration file; '' = nominal pinhole")),
      depth_scale_(DeclareParam<double>("depth_scale", 1000.0, "raw/m", "Z16 units per metre")),
      frames_(DeclareParam<int64_t>("frames", 0, "", "frames to capture; 0 = endless")),
      frame_out_(DeclareOutput<msgs::RgbdFrame>("frame", "captured frames")) {
  color_config_.device = DeclareParam<std::string>("device", "/dev/video0", "", "colour device");
  color_config_.width = DeclareParam<int>("width", 640, "px", "image width");
  color_config_.height = DeclareParam<int>("height", 480, "px", "image height");
  color_config_.fps = DeclareParam<double>("fps", 30.0, "Hz", "frame rate");
  color_config_.pixel_format =
      DeclareParam<std::string>("pixel_format", "auto", "", "'auto', 'YUYV' or 'MJPG'");
  color_config_.timeout_s =
      DeclareParam<double>("timeout_s", 2.0, "s", "longest wait for a frame before failing");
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
  calibration_ = std::make_shared<const core::CameraCalibration>(
      io::CalibrationForStream(calibration_path_, color_->width(), color_->height(), depth_scale_));
}

bool V4l2Camera::Tick() {
  if (frames_ > 0 && static_cast<int64_t>(seq_) >= frames_) return false;
  io::V4l2Capture::Frame color = color_->Grab();
  msgs::RgbdFrame frame;
  frame.header = {color.stamp_ns, seq_++, "camera"};
  frame.color_bgr8 = color.image;
  if (depth_) frame.depth_raw = depth_->Grab().image;
  frame.calibration = calibration_;
  frame_out_.Publish(std::move(frame));
  return true;
}

}  // namespace relume::nodes

RELUME_REGISTER_NODE(relume::nodes::V4l2Camera, "v4l2_camera",
                     "Live capture from a V4L2 device: YUYV or MJPEG colour, optional Z16 depth")
