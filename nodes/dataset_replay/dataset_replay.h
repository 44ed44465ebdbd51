#pragma once
// dataset_replay: plays a recorded RGB-D sequence (TUM RGB-D or 7-Scenes layout) into the graph.
//
//   outputs:  frame : RgbdFrame     colour + associated depth, stamped with the colour stamp
//             pose  : PoseStamped   ground truth at the frame's stamp; status kUninitialized
//                                   where the log has none (one per frame, lockstep contract)
//   params:   path (required)            dataset folder
//             calibration ("")           calibration file; "" = <path>/calib/camera.yaml
//             start (0), end (-1), stride (1)   frame range [start, end) and step; -1 = to the end
//             rate (1.0)                 realtime pacing factor on the log's stamps (2 = twice as
//             fast) loop (false)               start over at the end; stamps keep increasing
//             on_bad_frame ("skip")      "skip": report the file and go on; "stop": fail the graph
//             max_difference_s (0.02 s)  colour/depth/pose association tolerance

#include <memory>

#include "lib/graph/node.h"
#include "lib/io/rgbd_dataset.h"
#include "msgs/pose_stamped.h"
#include "msgs/rgbd_frame.h"

namespace relume::nodes {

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
