#pragma once
// libcamera_camera: live colour capture through libcamera. Built only when libcamera is found.
// The same contract as v4l2_camera, without depth.
//
//   outputs:  frame : RgbdFrame   colour only (depth_raw empty); stamps are sensor timestamps
//   parameters:
//     calibration : string = ""  calibration file; '' = a nominal 60-degree pinhole
//     frames : int = 0  frames to capture; 0 = endless
//     camera_id : string = ""  '' = first camera
//     width : int = 640 [px]  image width
//     height : int = 480 [px]  image height
//     fps : double = 30 [Hz]  frame rate
//     timeout_s : double = 2 [s]  a stall longer than this fails the graph

#include <memory>

#include "lib/graph/node.h"
#include "lib/io/libcamera_capture.h"
#include "msgs/rgbd_frame.h"

namespace relume::nodes {

class LibcameraCamera : public graph::Node {
 public:
  explicit LibcameraCamera(const graph::NodeConfig& config);
  void Start() override;
  bool Tick() override;

 private:
  io::LibcameraConfig camera_config_;
  std::string calibration_path_;
  int64_t frames_;
  graph::OutputPort<msgs::RgbdFrame>& frame_out_;
  std::unique_ptr<io::LibcameraCapture> capture_;
  std::shared_ptr<const core::CameraCalibration> calibration_;
  uint64_t seq_ = 0;
};

}  // namespace relume::nodes
