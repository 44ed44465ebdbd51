#pragma once
// v4l2_camera: live capture from a V4L2 device (webcams, RGB-D sensors exposing Z16 depth).
// Built only where linux/videodev2.h exists.
//
//   outputs:  frame : RgbdFrame   colour (YUYV or MJPG, converted to BGR) and, with depth_device,
//                                 the depth frame grabbed right after it; stamps on CLOCK_MONOTONIC
//   params:   device ("/dev/video0"), width (640 px), height (480 px), fps (30 Hz),
//             pixel_format ("auto" | "YUYV" | "MJPG"), depth_device ("" = none),
//             calibration ("" = nominal 60-degree pinhole), depth_scale (1000 raw/m, for Z16),
//             frames (0 = endless), timeout_s (2 s: a stall longer than this fails the graph)

#include <memory>

#include "lib/graph/node.h"
#include "lib/io/v4l2_capture.h"
#include "msgs/rgbd_frame.h"

namespace relume::nodes {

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
