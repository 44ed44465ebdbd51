#include "nodes/libcamera_camera/libcamera_camera.h"

#include "lib/graph/node_registry.h"
#include "lib/io/calibration_io.h"

namespace relume::nodes {

LibcameraCamera::LibcameraCamera(const graph::NodeConfig& config)
    : Node(config),
      calibration_path_(DeclareParam<std::string>("calibration", "", "",
                                                  "calibration file; '' = nominal pinhole")),
      frames_(DeclareParam<int64_t>("frames", 0, "", "frames to capture; 0 = endless")),
      frame_out_(DeclareOutput<msgs::RgbdFrame>("frame", "captured colour frames")) {
  camera_config_.camera_id = DeclareParam<std::string>("camera_id", "", "", "'' = first camera");
  camera_config_.width = DeclareParam<int>("width", 640, "px", "image width");
  camera_config_.height = DeclareParam<int>("height", 480, "px", "image height");
  camera_config_.fps = DeclareParam<double>("fps", 30.0, "Hz", "frame rate");
  camera_config_.timeout_s =
      DeclareParam<double>("timeout_s", 2.0, "s", "longest wait for a frame before failing");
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
