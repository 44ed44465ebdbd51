#include "nodes/dataset_replay/dataset_replay.h"

#include <filesystem>
#include <iostream>

#include "lib/graph/node_registry.h"
#include "lib/io/calibration_io.h"

namespace relume::nodes {
namespace {
const DatasetReplayParams kDefaults;
}  // namespace

DatasetReplay::DatasetReplay(const graph::NodeConfig& config)
    : Node(config),
      path_(DeclareRequiredParam<std::string>("path", "", "dataset folder (TUM or 7-Scenes)")),
      calibration_path_(DeclareParam("calibration", kDefaults.calibration, "",
                                     "calibration file; empty = <path>/calib/camera.yaml")),
      on_bad_frame_(DeclareParam("on_bad_frame", kDefaults.on_bad_frame, "",
                                 "'skip' (report and go on) or 'stop' (fail)")),
      start_(DeclareParam("start", kDefaults.start, "frames", "first frame index")),
      end_(DeclareParam("end", kDefaults.end, "frames", "one past the last frame; -1 = all")),
      stride_(DeclareParam("stride", kDefaults.stride, "frames", "play every stride-th frame")),
      rate_(DeclareParam("rate", kDefaults.rate, "x",
                         "realtime pacing factor on the log's stamps (2 = twice as fast)")),
      max_difference_s_(DeclareParam("max_difference_s", kDefaults.max_difference_s, "s",
                                     "colour/depth/pose association tolerance")),
      loop_(DeclareParam("loop", kDefaults.loop, "",
                         "start over at the end; stamps keep increasing")),
      frame_out_(DeclareOutput<msgs::RgbdFrame>("frame", "colour and depth")),
      pose_out_(DeclareOutput<msgs::PoseStamped>("pose", "ground-truth pose per frame")) {
  if (on_bad_frame_ != "skip" && on_bad_frame_ != "stop") {
    ThrowParamError("on_bad_frame", "must be 'skip' or 'stop', got '" + on_bad_frame_ + "'");
  }
  if (start_ < 0) ThrowParamError("start", "must be >= 0");
  if (end_ < -1) ThrowParamError("end", "must be -1 or >= 0");
  if (end_ >= 0 && end_ < start_) ThrowParamError("end", "must be >= start");
  if (stride_ < 1) ThrowParamError("stride", "must be >= 1");
  if (!(rate_ > 0)) ThrowParamError("rate", "must be > 0");
  if (!(max_difference_s_ >= 0)) ThrowParamError("max_difference_s", "must be >= 0");
}

void DatasetReplay::Start() {
  dataset_ = io::OpenRgbdDataset(path_, max_difference_s_);
  std::string calib = calibration_path_.empty() ? dataset_.calibration_path : calibration_path_;
  if (calib.empty()) {
    throw std::runtime_error(path_ +
                             ": no calib/camera.yaml in the dataset; set the parameter "
                             "'calibration' (calib/ has files for TUM, ICL-NUIM, 7-Scenes)");
  }
  calibration_ = std::make_shared<const core::CameraCalibration>(io::LoadCalibration(calib));
  const int64_t n = static_cast<int64_t>(dataset_.frames.size());
  const int64_t end = end_ < 0 ? n : std::min(end_, n);
  for (int64_t i = start_; i < end; i += stride_) order_.push_back(static_cast<size_t>(i));
  if (order_.empty()) {
    throw std::runtime_error(path_ + ": the range start=" + std::to_string(start_) +
                             " end=" + std::to_string(end_) + " selects none of its " +
                             std::to_string(n) + " frames");
  }
  first_stamp_ns_ = dataset_.frames[order_.front()].stamp_ns;
  t0_ = std::chrono::steady_clock::now();
}

bool DatasetReplay::Tick() {
  if (next_ == order_.size()) {
    if (!loop_) return false;
    const auto& frames = dataset_.frames;
    // Keep stamps increasing: the next pass starts one mean frame period after this one ended.
    const int64_t span = frames[order_.back()].stamp_ns - frames[order_.front()].stamp_ns;
    const int64_t period =
        order_.size() > 1 ? span / static_cast<int64_t>(order_.size() - 1) : 33333333;
    loop_offset_ns_ += span + period;
    next_ = 0;
  }
  const io::DatasetFrame& f = dataset_.frames[order_[next_++]];
  const int64_t stamp_ns = f.stamp_ns + loop_offset_ns_;
  if (mode() == graph::RunMode::kRealtime) {
    const double since_s = (stamp_ns - first_stamp_ns_) * 1e-9 / rate_;
    if (!SleepUntil(t0_ + std::chrono::nanoseconds(static_cast<int64_t>(since_s * 1e9)))) {
      return false;
    }
  }
  io::FrameImages images;
  try {
    images = io::LoadFrameImages(f, dataset_.layout, calibration_->intrinsics.width,
                                 calibration_->intrinsics.height);
  } catch (const io::DatasetError& e) {
    if (on_bad_frame_ == "stop") throw;
    ++bad_frames_;
    std::cerr << "relume: " << Context() << ": skipping bad frame: " << e.what() << "\n";
    return true;
  }
  msgs::RgbdFrame frame;
  frame.header = {stamp_ns, seq_, "camera"};
  frame.color_bgr8 = images.color_bgr8;
  frame.depth_raw = images.depth_raw;
  if (!images.depth_raw.empty()) frame.depth_stamp_ns = f.depth_stamp_ns;
  frame.calibration = calibration_;
  frame.exposure_s = f.exposure_s;
  msgs::PoseStamped pose;
  pose.header = {stamp_ns, seq_, "world"};
  if (f.world_from_camera) {
    pose.world_from_camera = core::ColorPoseFromTracked(*calibration_, *f.world_from_camera);
    pose.status = msgs::TrackingStatus::kOk;
  } else {
    pose.status = msgs::TrackingStatus::kUninitialized;
  }
  ++seq_;
  frame_out_.Publish(std::move(frame));
  pose_out_.Publish(std::move(pose));
  return true;
}

}  // namespace relume::nodes

RELUME_REGISTER_NODE(relume::nodes::DatasetReplay, "dataset_replay",
                     "Replays a TUM RGB-D or 7-Scenes sequence with its ground-truth poses")
