#include "nodes/dds_subscriber/dds_subscriber.h"

#include <algorithm>
#include <cmath>
#include <iostream>

#include "lib/core/stats.h"
#include "lib/graph/node_registry.h"
#include "lib/io/calibration_io.h"

namespace relume::nodes {
namespace {
const DdsSubscriberParams kDefaults;

io::RosImageView ViewOf(const io::RosImageData& d) {
  return {d.height, d.width, d.encoding, d.is_bigendian, d.step, d.data.data(), d.data.size()};
}
}  // namespace

DdsSubscriberNode::DdsSubscriberNode(const graph::NodeConfig& config)
    : Node(config),
      frame_out_(DeclareOutput<msgs::RgbdFrame>("frame", "colour and depth")),
      pose_out_(DeclareOutput<msgs::PoseStamped>("pose", "the camera's pose per frame")),
      pairer_(0, true) {
  auto& p = params_;
  p.domain_id = DeclareParam("domain_id", kDefaults.domain_id, "", "DDS domain (ROS_DOMAIN_ID)");
  p.reliability =
      DeclareParam("reliability", kDefaults.reliability, "", "'reliable' or 'best_effort'");
  p.depth = DeclareParam("depth", kDefaults.depth, "", "history depth (KEEP_LAST); 0 = KEEP_ALL");
  p.durability = DeclareParam(
      "durability", kDefaults.durability, "",
      "'volatile' (ROS 2's default) or 'transient_local' (ask for what the writer kept)");
  if (p.durability != "volatile" && p.durability != "transient_local") {
    ThrowParamError("durability",
                    "must be 'volatile' or 'transient_local', got '" + p.durability + "'");
  }
  p.lease_s =
      DeclareParam("lease_s", kDefaults.lease_s, "s", "liveliness lease of this participant");
  p.color_topic = DeclareParam("color_topic", kDefaults.color_topic, "", "colour images");
  p.depth_topic = DeclareParam("depth_topic", kDefaults.depth_topic, "", "depth images");
  p.info_topic = DeclareParam("info_topic", kDefaults.info_topic, "", "camera info");
  p.exposure_topic = DeclareParam("exposure_topic", kDefaults.exposure_topic, "",
                                  "relume_msgs/FrameExposure: each frame's reported exposure "
                                  "(RgbdFrame::exposure_s), of its colour's stamp; empty = none");
  p.pose_topic = DeclareParam("pose_topic", kDefaults.pose_topic, "",
                              "geometry_msgs/PoseStamped; empty = no poses");
  p.calibration = DeclareParam("calibration", kDefaults.calibration, "",
                               "calibration file; empty = from the camera info");
  p.frames = DeclareParam("frames", kDefaults.frames, "",
                          "end after this many frames; 0 = when the publisher leaves");
  p.wait_for_publisher_s = DeclareParam("wait_for_publisher_s", kDefaults.wait_for_publisher_s, "s",
                                        "how long to wait for a publisher; 0 = forever");
  p.on_publisher_lost = DeclareParam(
      "on_publisher_lost", kDefaults.on_publisher_lost, "",
      "'stop' (end; an error before `frames` frames) or 'wait' (wait wait_for_publisher_s for "
      "one to return)");
  p.max_difference_s = DeclareParam("max_difference_s", kDefaults.max_difference_s, "s",
                                    "colour/depth/pose association tolerance");
  p.max_held = DeclareParam("max_held", kDefaults.max_held, "",
                            "messages held for pairing; beyond, the oldest are dropped (counted)");
  if (p.reliability != "reliable" && p.reliability != "best_effort") {
    ThrowParamError("reliability",
                    "must be 'reliable' or 'best_effort', got '" + p.reliability + "'");
  }
  if (p.on_publisher_lost != "stop" && p.on_publisher_lost != "wait") {
    ThrowParamError("on_publisher_lost",
                    "must be 'stop' or 'wait', got '" + p.on_publisher_lost + "'");
  }
  if (p.depth < 0 || p.depth > 100000) ThrowParamError("depth", "must be 0 (keep all) .. 100000");
  if (p.domain_id < 0 || p.domain_id > 232) ThrowParamError("domain_id", "must be 0 .. 232");
  if (!(p.lease_s >= 0.5) || !std::isfinite(p.lease_s))
    ThrowParamError("lease_s", "must be >= 0.5");
  if (p.frames < 0) ThrowParamError("frames", "must be >= 0");
  if (!(p.wait_for_publisher_s >= 0)) ThrowParamError("wait_for_publisher_s", "must be >= 0");
  if (!(p.max_difference_s >= 0) || !std::isfinite(p.max_difference_s)) {
    ThrowParamError("max_difference_s", "must be finite and >= 0");
  }
  if (p.max_held < 2) ThrowParamError("max_held", "must be >= 2");
  pairer_ =
      Pairer(static_cast<int64_t>(std::llround(p.max_difference_s * 1e9)), !p.pose_topic.empty());
}

void DdsSubscriberNode::Start() {
  const auto& p = params_;
  if (!p.calibration.empty()) {
    calibration_ =
        std::make_shared<const core::CameraCalibration>(io::LoadCalibration(p.calibration));
  }
  io::DdsQos qos;
  qos.reliable = p.reliability == "reliable";
  qos.depth = static_cast<int>(p.depth);
  qos.transient_local = p.durability == "transient_local";
  qos.lease_s = p.lease_s;
  dds_ = std::make_unique<io::DdsSubscriber>(static_cast<int>(p.domain_id), qos);
  if (const std::string z = io::Describe(dds_->zombies_removed()); !z.empty()) {
    std::cerr << "relume: " << Context() << ": " << z << "\n";
  }
  dds_->AddTopic(p.color_topic, io::DdsKind::kImage);
  dds_->AddTopic(p.depth_topic, io::DdsKind::kImage);
  dds_->AddTopic(p.info_topic, io::DdsKind::kCameraInfo);
  if (!p.exposure_topic.empty()) dds_->AddTopic(p.exposure_topic, io::DdsKind::kExposure);
  if (!p.pose_topic.empty()) dds_->AddTopic(p.pose_topic, io::DdsKind::kPose);
  waiting_since_ = std::chrono::steady_clock::now();
}

void DdsSubscriberNode::Receive(io::DdsReceived r) {
  const auto& p = params_;
  if (auto* img = std::get_if<io::DdsImageSample>(&r.sample)) {
    if (r.topic == p.color_topic) {
      pairer_.AddColor(img->stamp_ns, {std::move(img->image), r.transit_ms});
    } else {
      pairer_.AddDepth(img->stamp_ns, {std::move(img->image), r.transit_ms});
    }
  } else if (auto* info = std::get_if<io::DdsCameraInfoSample>(&r.sample)) {
    if (calibration_) return;
    core::CameraCalibration c;
    try {
      c.intrinsics = io::IntrinsicsFromCameraInfo(info->info);
    } catch (const io::RosImageError& e) {
      throw std::runtime_error("topic '" + p.info_topic + "': " + e.what() +
                               "; set the parameter 'calibration'");
    }
    c.source = "dds:" + p.info_topic;
    calibration_ = std::make_shared<const core::CameraCalibration>(std::move(c));
  } else if (auto* pose = std::get_if<io::DdsPoseSample>(&r.sample)) {
    pairer_.AddPose(pose->stamp_ns, pose->pose);
  } else if (auto* e = std::get_if<io::DdsExposureSample>(&r.sample)) {
    pairer_.AddExposure(e->stamp_ns, e->exposure_s);
  }
  // A stream that stalls (a partner that never comes, no camera info) holds at most max_held
  // messages: the oldest frame is settled with what it has, or dropped (counted).
  while (pairer_.held() > static_cast<size_t>(p.max_held)) {
    auto f = pairer_.SettleOldest();
    if (f && calibration_) {
      PublishFrame(*f);
    } else if (f) {
      ++bad_frames_;
      std::cerr << "relume: " << Context() << ": frame at " << f->stamp_ns
                << " ns dropped: no camera info on '" << p.info_topic << "' yet\n";
    }
  }
}

bool DdsSubscriberNode::Emit() {
  // No camera info yet: frames wait, since none can be decoded without its size.
  if (!calibration_) return false;
  auto f = pairer_.Next();
  if (!f) return false;
  PublishFrame(*f);
  return true;
}

void DdsSubscriberNode::PublishFrame(Pairer::Frame& f) {
  msgs::RgbdFrame frame;
  try {
    // The unit of the first depth frame fixes depth_raw's for the stream (16UC1 mm stays exact).
    if (calibration_->source.rfind("dds:", 0) == 0 && seq_ == 0) {
      auto c = std::make_shared<core::CameraCalibration>(*calibration_);
      c->depth_scale =
          f.depth.image.encoding == "16UC1" || f.depth.image.encoding == "mono16" ? 1000.0 : 5000.0;
      calibration_ = c;
    }
    const auto& k = calibration_->intrinsics;
    frame.color_bgr8 = io::ColorFromRosImage(ViewOf(f.color.image));
    frame.depth_raw = io::DepthFromRosImage(ViewOf(f.depth.image), calibration_->depth_scale);
    for (const cv::Mat* m : {&frame.color_bgr8, &frame.depth_raw}) {
      if (m->cols != k.width || m->rows != k.height) {
        throw io::RosImageError("image is " + std::to_string(m->cols) + "x" +
                                std::to_string(m->rows) + ", the calibration's " +
                                std::to_string(k.width) + "x" + std::to_string(k.height));
      }
    }
  } catch (const io::RosImageError& e) {
    ++bad_frames_;
    std::cerr << "relume: " << Context() << ": skipping the frame at " << f.stamp_ns
              << " ns (topics '" << params_.color_topic << "', '" << params_.depth_topic
              << "'): " << e.what() << "\n";
    return;
  }
  frame.header = {f.stamp_ns, seq_, "camera"};
  frame.calibration = calibration_;
  frame.exposure_s = f.exposure_s;
  frame.depth_stamp_ns = f.depth_stamp_ns;
  msgs::PoseStamped pose;
  pose.header = {f.stamp_ns, seq_, "world"};
  pose.status =
      f.world_from_camera ? msgs::TrackingStatus::kOk : msgs::TrackingStatus::kUninitialized;
  // Poses of another frame (a depth camera's, a body's) are moved to the colour camera's, as
  // dataset_replay and rosbag_replay move them: a camera info never places one, a file may.
  if (f.world_from_camera) {
    pose.world_from_camera = core::ColorPoseFromTracked(*calibration_, *f.world_from_camera);
  }
  transit_ms_.push_back(std::max(f.color.transit_ms, f.depth.transit_ms));
  ++seq_;
  frame_out_.Publish(std::move(frame));
  pose_out_.Publish(std::move(pose));
}

bool DdsSubscriberNode::Finish(const std::string& why) {
  // What is held settles with what came, up to `frames`.
  pairer_.Flush();
  while ((params_.frames == 0 || seq_ < static_cast<uint64_t>(params_.frames)) && Emit()) {
  }
  std::cerr << "relume: " << Context() << ": " << why << "; received " << seq_ << " frames ("
            << bad_frames_ << " bad, " << pairer_.dropped_color() << " colour and "
            << pairer_.dropped_depth() << " depth without a partner), transit median "
            << core::Median(transit_ms_) << " ms, p99 " << core::Percentile(transit_ms_, 0.99)
            << " ms, first frame " << (transit_ms_.empty() ? 0.0 : transit_ms_.front()) << " ms\n";
  return false;
}

bool DdsSubscriberNode::Tick() {
  const auto& p = params_;
  while (true) {
    if (p.frames > 0 && seq_ >= static_cast<uint64_t>(p.frames)) {
      return Finish(std::to_string(p.frames) + " frames, as asked");
    }
    const std::string bad = dds_->Incompatibility();
    if (!bad.empty()) throw std::runtime_error(bad);
    if (Emit()) return true;
    if (auto r = dds_->Take(std::chrono::milliseconds(50))) {
      Receive(std::move(*r));
      continue;
    }
    if (StopRequested()) return Finish("stopped");
    const auto now = std::chrono::steady_clock::now();
    // The camera's publisher is the one whose loss ends the stream (poses may come from
    // another, a robot's SLAM).
    if (dds_->Matched(p.color_topic) > 0) {
      had_publisher_ = true;
      waiting_since_ = now;
      continue;
    }
    const double waited_s = std::chrono::duration<double>(now - waiting_since_).count();
    if (had_publisher_) {
      std::cerr << "relume: " << Context() << ": the publisher left (or was not heard from for "
                << p.lease_s << " s, its lease) after " << seq_ << " frames\n";
      had_publisher_ = false;
      waiting_since_ = now;
      if (p.on_publisher_lost == "stop") {
        Finish("the publisher left");
        if (p.frames > 0 && seq_ < static_cast<uint64_t>(p.frames)) {
          throw std::runtime_error("the publisher was lost after " + std::to_string(seq_) + " of " +
                                   std::to_string(p.frames) + " frames");
        }
        return false;
      }
      continue;
    }
    if (p.wait_for_publisher_s > 0 && waited_s > p.wait_for_publisher_s) {
      throw std::runtime_error("no publisher on '" + p.color_topic + "' within " +
                               std::to_string(p.wait_for_publisher_s) +
                               " s (wait_for_publisher_s)");
    }
  }
}

}  // namespace relume::nodes

RELUME_REGISTER_NODE(relume::nodes::DdsSubscriberNode, "dds_subscriber",
                     "Receives frames and poses as ROS 2 topics over Fast DDS")
