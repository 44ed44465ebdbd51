#include "nodes/rosbag_replay/rosbag_replay.h"

#include <iostream>

#include "lib/graph/node_registry.h"
#include "lib/io/calibration_io.h"

namespace relume::nodes {
namespace {
const RosbagReplayParams kDefaults;

// The depth_raw unit for a bag's depth: millimetres stay exact; metres get TUM's 0.2 mm.
double DepthScaleFor(const std::string& encoding) {
  return encoding.rfind("16UC1", 0) == 0 || encoding == "mono16" || encoding == "png" ? 1000.0
                                                                                      : 5000.0;
}
}  // namespace

RosbagReplay::RosbagReplay(const graph::NodeConfig& config)
    : Node(config),
      bag_(DeclareRequiredParam<std::string>("bag", "", "ROS 1 bag file")),
      frame_out_(DeclareOutput<msgs::RgbdFrame>("frame", "colour and depth")),
      pose_out_(DeclareOutput<msgs::PoseStamped>("pose", "the camera's pose per frame")) {
  auto& p = params_;
  p.calibration = DeclareParam("calibration", kDefaults.calibration, "",
                               "calibration file; empty = from the CameraInfo topic");
  p.topics.color = DeclareParam("color_topic", kDefaults.topics.color, "",
                                "sensor_msgs/Image or CompressedImage");
  p.topics.depth = DeclareParam("depth_topic", kDefaults.topics.depth, "",
                                "Image (16UC1 mm, 32FC1 m) or compressedDepth");
  p.topics.info = DeclareParam("info_topic", kDefaults.topics.info, "", "sensor_msgs/CameraInfo");
  p.topics.pose = DeclareParam("pose_topic", kDefaults.topics.pose, "",
                               "geometry_msgs/PoseStamped; empty = poses from /tf and /tf_static");
  p.topics.exposure =
      DeclareParam("exposure_topic", kDefaults.topics.exposure, "",
                   "relume_msgs/FrameExposure, each frame's reported exposure "
                   "(RgbdFrame::exposure_s) where the bag has one; empty = none read");
  p.topics.world_frame =
      DeclareParam("world_frame", kDefaults.topics.world_frame, "", "tf frame the poses are in");
  p.topics.camera_frame = DeclareParam("camera_frame", kDefaults.topics.camera_frame, "",
                                       "tf frame of the camera; empty = the colour images' "
                                       "frame_id");
  p.on_bad_frame = DeclareParam("on_bad_frame", kDefaults.on_bad_frame, "",
                                "'skip' (report and go on) or 'stop' (fail)");
  p.start = DeclareParam("start", kDefaults.start, "frames", "first frame index");
  p.end = DeclareParam("end", kDefaults.end, "frames", "one past the last frame; -1 = all");
  p.rate = DeclareParam("rate", kDefaults.rate, "x",
                        "realtime pacing factor on the bag's stamps (2 = twice as fast)");
  p.max_difference_s = DeclareParam("max_difference_s", kDefaults.max_difference_s, "s",
                                    "colour/depth/pose association tolerance");
  if (p.on_bad_frame != "skip" && p.on_bad_frame != "stop") {
    ThrowParamError("on_bad_frame", "must be 'skip' or 'stop', got '" + p.on_bad_frame + "'");
  }
  if (p.start < 0) ThrowParamError("start", "must be >= 0");
  if (p.end < -1) ThrowParamError("end", "must be -1 or >= 0");
  if (p.end >= 0 && p.end < p.start) ThrowParamError("end", "must be >= start");
  if (!(p.rate > 0)) ThrowParamError("rate", "must be > 0");
  if (!(p.max_difference_s >= 0)) ThrowParamError("max_difference_s", "must be >= 0");
  if (p.topics.color.empty()) ThrowParamError("color_topic", "must not be empty");
  if (p.topics.depth.empty()) ThrowParamError("depth_topic", "must not be empty");
}

void RosbagReplay::Start() {
  reader_ = std::make_unique<io::RosbagReader>(bag_, params_.topics, params_.max_difference_s);
  core::CameraCalibration calib;
  if (!params_.calibration.empty()) {
    calib = io::LoadCalibration(params_.calibration);
  } else if (reader_->camera_info()) {
    try {
      calib.intrinsics = io::IntrinsicsFromCameraInfo(*reader_->camera_info());
    } catch (const io::RosImageError& e) {
      throw io::RosbagError(bag_ + ": topic '" + params_.topics.info + "' message #0: " + e.what());
    }
    calib.source = bag_ + ":" + params_.topics.info;
    calib.depth_scale = DepthScaleFor(reader_->depth_encoding());
  } else {
    throw io::RosbagError(bag_ + ": no calibration: camera info topic '" + params_.topics.info +
                          "' has no message; set the parameter 'calibration'");
  }
  calibration_ = std::make_shared<const core::CameraCalibration>(std::move(calib));
  const int64_t n = static_cast<int64_t>(reader_->frames());
  if (params_.start >= n) {
    throw std::runtime_error(bag_ + ": start=" + std::to_string(params_.start) +
                             " selects none of its " + std::to_string(n) + " frames");
  }
  std::cerr << "relume: " << Context() << ": " << bag_ << ": " << n << " frames, "
            << reader_->frames_with_pose() << " with a pose";
  if (reader_->frames_with_exposure() > 0) {
    std::cerr << ", " << reader_->frames_with_exposure() << " with an exposure";
  }
  if (reader_->frames_with_pose() < reader_->frames()) {
    std::cerr << " (first without: " << reader_->first_pose_failure() << ")";
  }
  std::cerr << "\n";
  t0_ = std::chrono::steady_clock::now();
}

bool RosbagReplay::Tick() {
  const int64_t end = params_.end < 0 ? static_cast<int64_t>(reader_->frames()) : params_.end;
  const auto& k = calibration_->intrinsics;
  while (true) {
    if (static_cast<int64_t>(index_) >= end) return Finish();
    std::optional<io::BagFrame> f;
    try {
      f = reader_->Next(calibration_->depth_scale, k.width, k.height);
    } catch (const io::RosbagError& e) {
      ++index_;
      if (params_.on_bad_frame == "stop") throw;
      ++bad_frames_;
      std::cerr << "relume: " << Context() << ": skipping bad frame: " << e.what() << "\n";
      continue;
    }
    if (!f) return Finish();
    if (static_cast<int64_t>(index_++) < params_.start) continue;
    if (first_stamp_ns_ < 0) first_stamp_ns_ = f->stamp_ns;
    if (mode() == graph::RunMode::kRealtime) {
      const double since_s = (f->stamp_ns - first_stamp_ns_) * 1e-9 / params_.rate;
      if (!SleepUntil(t0_ + std::chrono::nanoseconds(static_cast<int64_t>(since_s * 1e9)))) {
        return false;
      }
    }
    depth_dropped_ += f->depth_out_of_range;
    msgs::RgbdFrame frame;
    frame.header = {f->stamp_ns, seq_, "camera"};
    frame.color_bgr8 = std::move(f->color_bgr8);
    frame.depth_raw = std::move(f->depth_raw);
    frame.depth_stamp_ns = f->depth_stamp_ns;
    frame.calibration = calibration_;
    frame.exposure_s = f->exposure_s;
    msgs::PoseStamped pose;
    pose.header = {f->stamp_ns, seq_, "world"};
    if (f->world_from_camera) {
      pose.world_from_camera = core::ColorPoseFromTracked(*calibration_, *f->world_from_camera);
      pose.status = msgs::TrackingStatus::kOk;
    } else {
      pose.status = msgs::TrackingStatus::kUninitialized;
    }
    ++seq_;
    frame_out_.Publish(std::move(frame));
    pose_out_.Publish(std::move(pose));
    return true;
  }
}

bool RosbagReplay::Finish() {
  if (bad_frames_ || depth_dropped_) {
    std::cerr << "relume: " << Context() << ": " << bad_frames_ << " bad frames skipped, "
              << depth_dropped_ << " depth readings beyond " << 65535.0 / calibration_->depth_scale
              << " m dropped\n";
  }
  return false;
}

}  // namespace relume::nodes

RELUME_REGISTER_NODE(relume::nodes::RosbagReplay, "rosbag_replay",
                     "Replays a ROS 1 bag's colour, depth, camera info and poses")
