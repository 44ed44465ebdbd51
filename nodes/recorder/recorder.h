#pragma once
// recorder: writes RgbdFrame (and PoseStamped) streams to the TUM RGB-D layout, with the
// calibration, so that a live session can be replayed headless by dataset_replay, bit for bit.
//
//   inputs:   frame : RgbdFrame     [blocking(8)] every frame is written
//             pose  : PoseStamped   [blocking(8)] only with record_poses; status ok only
//   parameters:
//     out : string (required)  output folder
//     record_poses : bool = true  record a pose stream too

#include <memory>

#include "lib/graph/node.h"
#include "lib/io/tum_writer.h"
#include "msgs/pose_stamped.h"
#include "msgs/rgbd_frame.h"

namespace relume::nodes {

struct RecorderParams {
  bool record_poses = true;
};

class Recorder : public graph::Node {
 public:
  explicit Recorder(const graph::NodeConfig& config);
  void Start() override;
  void OnEndOfStream() override;

 private:
  void OnFrame(const std::shared_ptr<const msgs::RgbdFrame>& frame);
  void OnPose(const std::shared_ptr<const msgs::PoseStamped>& pose);

  std::string out_;
  bool record_poses_;
  std::unique_ptr<io::TumWriter> writer_;
  const core::CameraCalibration* calibration_written_ = nullptr;
};

}  // namespace relume::nodes
