#pragma once
// dataset_replay: plays a recorded RGB-D sequence (TUM RGB-D or 7-Scenes layout) into the graph.
//
//   outputs:  frame : RgbdFrame     colour + associated depth, stamped with the colour stamp
//             pose  : PoseStamped   the colour camera's ground truth at the frame's stamp: the
//                                   log's pose carried by the calibration's tracked_from_color
//                                   (a 7-Scenes log's poses are its depth camera's); status
//                                   kUninitialized where the log has none (one per frame,
//                                   lockstep contract)
//   parameters:
//     path : string (required)  dataset folder (TUM or 7-Scenes)
//     calibration : string = ""  calibration file; empty = <path>/calib/camera.yaml
//     on_bad_frame : string = "skip"  'skip' (report and go on) or 'stop' (fail)
//     start : int = 0 [frames]  first frame index
//     end : int = -1 [frames]  one past the last frame; -1 = all
//     stride : int = 1 [frames]  play every stride-th frame
//     rate : double = 1 [x]  realtime pacing factor on the log's stamps (2 = twice as fast)
//     max_difference_s : double = 0.02 [s]  colour/depth/pose association tolerance
//     loop : bool = false  start over at the end; stamps keep increasing

#include <memory>

#include "lib/graph/node.h"
#include "lib/io/rgbd_dataset.h"
#include "msgs/pose_stamped.h"
#include "msgs/rgbd_frame.h"

namespace relume::nodes {

struct DatasetReplayParams {
  std::string calibration;  // "" = <path>/calib/camera.yaml
  std::string on_bad_frame = "skip";
  int64_t start = 0, end = -1, stride = 1;
  double rate = 1.0;
  double max_difference_s = io::kAssociationToleranceS;
  bool loop = false;
};

class DatasetReplay : public graph::Node {
 public:
  explicit DatasetReplay(const graph::NodeConfig& config);
  void Start() override;
  bool Tick() override;

 private:
  std::string path_, calibration_path_, on_bad_frame_;
  int64_t start_, end_, stride_;
  double rate_, max_difference_s_;
  bool loop_;
  graph::OutputPort<msgs::RgbdFrame>& frame_out_;
  graph::OutputPort<msgs::PoseStamped>& pose_out_;

  io::RgbdDataset dataset_;
  std::shared_ptr<const core::CameraCalibration> calibration_;
  std::vector<size_t> order_;  // indices into dataset_.frames after start/end/stride
  size_t next_ = 0;
  uint64_t seq_ = 0;
  int64_t loop_offset_ns_ = 0;
  std::chrono::steady_clock::time_point t0_;
  int64_t first_stamp_ns_ = 0;
  uint64_t bad_frames_ = 0;
};

}  // namespace relume::nodes
