#pragma once
// v4l2_camera: live capture from a V4L2 device (webcams, RGB-D sensors exposing Z16 depth).
// Built only where linux/videodev2.h exists.
//
//   outputs:  frame : RgbdFrame   colour (YUYV or MJPG, converted to BGR) and, with depth_device,
//                                 the depth frame grabbed right after it; stamps on
//                                 CLOCK_MONOTONIC; each with its exposure as the driver reports
//                                 it, and exposure_fixed in the calibration where the device holds
//                                 exposure and white balance
//   parameters:
//     depth_device : string = ""  Z16 depth device; '' = none
//     calibration : string = ""  calibration file; '' = a nominal 60-degree pinhole
//     depth_scale : double = 1000 [raw/m]  Z16 units per metre
//     frames : int = 0  frames to capture; 0 = endless
//     device : string = "/dev/video0"  colour device
//     width : int = 640 [px]  image width
//     height : int = 480 [px]  image height
//     fps : double = 30 [Hz]  frame rate
//     pixel_format : string = "auto"  'auto', 'YUYV' or 'MJPG'
//     timeout_s : double = 2 [s]  a stall longer than this fails the graph
//     auto_exposure : bool = false  false: manual exposure, held (learning assumes it)
//     exposure_100us : int = -1 [100us]  manual exposure; -1 = as the device has it
//     auto_white_balance : bool = false  false: white balance held
//     white_balance_k : int = -1 [K]  white-balance temperature; -1 = as the device has it

#include <memory>

#include "lib/graph/node.h"
#include "lib/io/v4l2_capture.h"
#include "msgs/rgbd_frame.h"

namespace relume::nodes {

// What the node adds to io::V4l2Config.
struct V4l2CameraParams {
  std::string depth_device;   // "" = no depth
  std::string calibration;    // "" = a nominal pinhole
  double depth_scale = 1000;  // Z16 cameras report millimetres
  int64_t frames = 0;         // 0 = endless
};

class V4l2Camera : public graph::Node {
 public:
  explicit V4l2Camera(const graph::NodeConfig& config);
  void Start() override;
  bool Tick() override;

 private:
  io::V4l2Config color_config_;
  std::string depth_device_, calibration_path_;
  double depth_scale_;
  int64_t frames_;
  graph::OutputPort<msgs::RgbdFrame>& frame_out_;
  std::unique_ptr<io::V4l2Capture> color_, depth_;
  std::shared_ptr<const core::CameraCalibration> calibration_;
  uint64_t seq_ = 0;
};

}  // namespace relume::nodes
