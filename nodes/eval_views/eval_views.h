#pragma once
// eval_views: plays a reference sequence's held-out views (lib/eval/eval_views.h) as camera
// frames, so that an AR renderer renders them exactly as it renders a live stream. Each view is
// stamped after every frame of the sequence, so that a lockstep graph renders it with what it
// learned from all of them; its sequence number is its index in views.json.
//
//   outputs:
//     frame : RgbdFrame  the view's background I_B (<view>_real.png) and its depth, when there
//     pose : PoseStamped  the view's pose, the colour camera's (as dataset_replay's)
//   parameters:
//     dataset : string (required)  the sequence folder
//     calibration : string = ""  calibration file; "" = <dataset>/calib/camera.yaml
//     count : int = -1  the first n views; -1 = all

#include <memory>
#include <string>
#include <vector>

#include "lib/eval/eval_views.h"
#include "lib/graph/node.h"
#include "msgs/pose_stamped.h"
#include "msgs/rgbd_frame.h"

namespace relume::nodes {

struct EvalViewsNodeParams {
  std::string dataset, calibration;
  int count = -1;
};

class EvalViewsNode : public graph::Node {
 public:
  explicit EvalViewsNode(const graph::NodeConfig& config);
  void Start() override;
  bool Tick() override;

 private:
  EvalViewsNodeParams params_;
  graph::OutputPort<msgs::RgbdFrame>& frame_out_;
  graph::OutputPort<msgs::PoseStamped>& pose_out_;
  std::shared_ptr<const core::CameraCalibration> calibration_;
  std::vector<eval::EvalView> views_;
  int64_t first_stamp_ns_ = 0;
  size_t next_ = 0;
};

}  // namespace relume::nodes
