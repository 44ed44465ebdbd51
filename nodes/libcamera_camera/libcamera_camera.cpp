#include "nodes/libcamera_camera/libcamera_camera.h"

#include "lib/graph/node_registry.h"
#include "lib/io/calibration_io.h"

namespace relume::nodes {

LibcameraCamera::LibcameraCamera(const graph::NodeConfig& config)
    : Node(config),
      calibration_path_(DeclareParam("calibration", std::string(), "",
                                     "calibration file; '' = a nominal 60-degree pinhole")),
      frames_(DeclareParam("frames", int64_t{0}, "", "frames to capture; 0 = endless")),
      frame_out_(DeclareOutput<msgs::RgbdFrame>("frame", "captured colour frames")) {
  auto& c = camera_config_;
  c.camera_id = DeclareParam("camera_id", c.camera_id, "", "'' = first camera");
  c.width = DeclareParam("width", c.width, "px", "image width");
  c.height = DeclareParam("height", c.height, "px", "image height");
  c.fps = DeclareParam("fps", c.fps, "Hz", "frame rate");
  c.timeout_s =
      DeclareParam("timeout_s", c.timeout_s, "s", "a stall longer than this fails the graph");
  if (camera_config_.width < 1) ThrowParamError("width", "must be >= 1");
  if (camera_config_.height < 1) ThrowParamError("height", "must be >= 1");
  if (!(camera_config_.fps > 0)) ThrowParamError("fps", "must be > 0");
  if (!(camera_config_.timeout_s > 0)) ThrowParamError("timeout_s", "must be > 0");
  if (frames_ < 0) ThrowParamError("frames", "must be >= 0");
}

void LibcameraCamera::Start() {
  capture_ = std::make_unique<io::LibcameraCapture>(camera_config_);
  calibration_ = std::make_shared<const core::CameraCalibration>(
      io::CalibrationForStream(calibration_path_, capture_->width(), capture_->height(), 1000.0));
}

bool LibcameraCamera::Tick() {
  if (frames_ > 0 && static_cast<int64_t>(seq_) >= frames_) return false;
  io::LibcameraCapture::Frame f = capture_->Grab();
  msgs::RgbdFrame frame;
  frame.header = {f.stamp_ns, seq_++, "camera"};
  frame.color_bgr8 = f.image;
  frame.calibration = calibration_;
  frame_out_.Publish(std::move(frame));
  return true;
}

}  // namespace relume::nodes

RELUME_REGISTER_NODE(relume::nodes::LibcameraCamera, "libcamera_camera",
                     "Live colour capture through libcamera")
