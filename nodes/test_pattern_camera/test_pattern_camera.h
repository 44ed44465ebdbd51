#pragma once
// test_pattern_camera: a stand-in camera that needs no hardware and no files.
//
//   outputs:  frame : RgbdFrame     synthetic colour + depth (lib/io/test_pattern.h)
//             pose  : PoseStamped   identity pose, status ok, same stamp as the frame
//   parameters:
//     width : int = 640 [px]  image width
//     height : int = 480 [px]  image height
//     frames : int = 30  frames to emit; 0 = endless
//     rate_hz : double = 30 [Hz]  frame rate of stamps and pacing
//     focal_px : double = 525 [px]  focal length fx = fy
//     depth_scale : double = 5000 [raw/m]  raw depth units per metre

#include <memory>

#include "lib/graph/node.h"
#include "msgs/pose_stamped.h"
#include "msgs/rgbd_frame.h"

namespace relume::nodes {

struct TestPatternCameraParams {
  int width = 640, height = 480;
  int64_t frames = 30;  // 0 = endless
  double rate_hz = 30;
  double focal_px = 525;
};

class TestPatternCamera : public graph::Node {
 public:
  explicit TestPatternCamera(const graph::NodeConfig& config);
  void Start() override;
  bool Tick() override;

 private:
  int width_, height_;
  int64_t frames_;
  double rate_hz_;
  std::shared_ptr<const core::CameraCalibration> calibration_;
  graph::OutputPort<msgs::RgbdFrame>& frame_out_;
  graph::OutputPort<msgs::PoseStamped>& pose_out_;
  int64_t index_ = 0;
  std::chrono::steady_clock::time_point t0_;
};

}  // namespace relume::nodes
