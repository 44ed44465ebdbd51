#include "nodes/recorder/recorder.h"

#include <iostream>

#include "lib/graph/node_registry.h"

namespace relume::nodes {

Recorder::Recorder(const graph::NodeConfig& config) : Node(config) {
  out_ = DeclareRequiredParam<std::string>("out", "", "output folder");
  record_poses_ =
      DeclareParam("record_poses", RecorderParams{}.record_poses, "", "record a pose stream too");
  // A recorder that drops frames is no recorder: its queues block even in realtime mode.
  DeclareInput<msgs::RgbdFrame>(
      "frame", [this](const auto& m) { OnFrame(m); }, "frames to write",
      graph::QueuePolicy::Blocking(8));
  if (record_poses_) {
    DeclareInput<msgs::PoseStamped>(
        "pose", [this](const auto& m) { OnPose(m); }, "poses to write",
        graph::QueuePolicy::Blocking(8));
  }
  if (out_.empty() && !config.describe_only) ThrowParamError("out", "must not be empty");
}

void Recorder::Start() {
  writer_ = std::make_unique<io::TumWriter>(out_);
}

void Recorder::OnFrame(const std::shared_ptr<const msgs::RgbdFrame>& frame) {
  if (!frame->calibration) throw std::runtime_error("frame without calibration");
  if (calibration_written_ != frame->calibration.get()) {
    if (calibration_written_) {
      std::cerr << "relume: " << Context()
                << ": calibration changed mid-stream; keeping the first\n";
    } else {
      writer_->WriteCalibration(*frame->calibration);
    }
    calibration_written_ = frame->calibration.get();
  }
  writer_->WriteFrame(frame->header.stamp_ns, frame->color_bgr8, frame->depth_raw,
                      frame->exposure_s, frame->depth_stamp_ns);
}

void Recorder::OnPose(const std::shared_ptr<const msgs::PoseStamped>& pose) {
  if (pose->status == msgs::TrackingStatus::kOk) {
    writer_->WritePose(pose->header.stamp_ns, pose->world_from_camera);
  }
}

void Recorder::OnEndOfStream() {
  std::cerr << "relume: " << Context() << ": wrote " << writer_->frames() << " frames to " << out_
            << "\n";
}

}  // namespace relume::nodes

RELUME_REGISTER_NODE(relume::nodes::Recorder, "recorder",
                     "Writes RgbdFrame and PoseStamped streams as a TUM RGB-D sequence")
