#include "nodes/eval_views/eval_views.h"

#include <filesystem>

#include "lib/graph/node_registry.h"
#include "lib/io/calibration_io.h"
#include "lib/io/rgbd_dataset.h"

namespace relume::nodes {

EvalViewsNode::EvalViewsNode(const graph::NodeConfig& config)
    : Node(config),
      frame_out_(DeclareOutput<msgs::RgbdFrame>("frame", "each view's I_B and depth")),
      pose_out_(DeclareOutput<msgs::PoseStamped>("pose", "each view's pose")) {
  params_.dataset = DeclareRequiredParam<std::string>("dataset", "", "the sequence folder");
  params_.calibration = DeclareParam("calibration", params_.calibration, "",
                                     "calibration file; \"\" = <dataset>/calib/camera.yaml");
  params_.count = DeclareParam("count", params_.count, "", "the first n views; -1 = all");
  if (params_.count < -1 || params_.count == 0) ThrowParamError("count", "must be -1 or >= 1");
}

void EvalViewsNode::Start() {
  const io::RgbdDataset ds = io::OpenRgbdDataset(params_.dataset);
  const std::string calib = params_.calibration.empty() ? ds.calibration_path : params_.calibration;
  if (calib.empty()) {
    throw std::runtime_error(params_.dataset +
                             ": no calib/camera.yaml in the dataset; set 'calibration'");
  }
  calibration_ = std::make_shared<const core::CameraCalibration>(io::LoadCalibration(calib));
  views_ = eval::LoadEvalViews(params_.dataset, {.real = true}, *calibration_);
  if (params_.count > 0 && static_cast<size_t>(params_.count) < views_.size()) {
    views_.resize(static_cast<size_t>(params_.count));
  }
  // One second after the last frame, then one per view.
  first_stamp_ns_ = (ds.frames.empty() ? 0 : ds.frames.back().stamp_ns) + 1000000000LL;
}

bool EvalViewsNode::Tick() {
  if (next_ == views_.size()) return false;
  const eval::EvalView& v = views_[next_];
  const int64_t stamp_ns = first_stamp_ns_ + static_cast<int64_t>(next_) * 1000000000LL;
  msgs::RgbdFrame frame;
  frame.header = {stamp_ns, next_, "camera"};
  frame.color_bgr8 = v.real_bgr8;
  frame.depth_raw = v.real_depth;
  frame.calibration = calibration_;
  msgs::PoseStamped pose;
  pose.header = {stamp_ns, next_, "world"};
  pose.world_from_camera = v.world_from_camera;
  pose.status = msgs::TrackingStatus::kOk;
  ++next_;
  frame_out_.Publish(std::move(frame));
  pose_out_.Publish(std::move(pose));
  return true;
}

}  // namespace relume::nodes

RELUME_REGISTER_NODE(relume::nodes::EvalViewsNode, "eval_views",
                     "Plays a reference sequence's held-out views as camera frames")
