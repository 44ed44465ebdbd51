#pragma once
// test_pattern_camera: a stand-in camera that needs no hardware and no files.
//
//   outputs:  frame : RgbdFrame     synthetic colour + depth (lib/io/test_pattern.h)
//             pose  : PoseStamped   identity pose, status ok, same stamp as the frame
//   params:   width (px, 640), height (px, 480), frames (count, 30; 0 = endless),
//             rate_hz (Hz, 30; pacing in realtime mode, stamps in both),
//             fx, fy (px, 525), depth_scale (raw units per m, 5000)

#include <memory>

#include "lib/graph/node.h"
#include "msgs/pose_stamped.h"
#include "msgs/rgbd_frame.h"

namespace relume::nodes {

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
