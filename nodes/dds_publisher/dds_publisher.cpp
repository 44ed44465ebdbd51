#include "nodes/dds_publisher/dds_publisher.h"

#include <algorithm>
#include <cmath>
#include <iostream>

#include "lib/graph/node_registry.h"

namespace relume::nodes {
namespace {
const DdsPublisherParams kDefaults;

std::chrono::milliseconds Ms(double s) {
  return std::chrono::milliseconds(static_cast<int64_t>(std::llround(s * 1e3)));
}
}  // namespace

DdsPublisherNode::DdsPublisherNode(const graph::NodeConfig& config) : Node(config) {
  auto& p = params_;
  p.domain_id = DeclareParam("domain_id", kDefaults.domain_id, "", "DDS domain (ROS_DOMAIN_ID)");
  p.reliability =
      DeclareParam("reliability", kDefaults.reliability, "", "'reliable' or 'best_effort'");
  p.depth = DeclareParam("depth", kDefaults.depth, "", "history depth (KEEP_LAST); 0 = KEEP_ALL");
  p.durability =
      DeclareParam("durability", kDefaults.durability, "",
                   "'transient_local' (keep the last `depth` for late readers) or 'volatile'");
  if (p.durability != "volatile" && p.durability != "transient_local") {
    ThrowParamError("durability",
                    "must be 'volatile' or 'transient_local', got '" + p.durability + "'");
  }
  p.lease_s = DeclareParam("lease_s", kDefaults.lease_s, "s",
                           "liveliness lease: a killed peer is noticed after this");
  p.color_topic = DeclareParam("color_topic", kDefaults.color_topic, "", "colour images");
  p.depth_topic = DeclareParam("depth_topic", kDefaults.depth_topic, "", "depth images");
  p.info_topic = DeclareParam("info_topic", kDefaults.info_topic, "", "camera info, one per frame");
  p.exposure_topic =
      DeclareParam("exposure_topic", kDefaults.exposure_topic, "",
                   "relume_msgs/FrameExposure, before each frame whose camera reported its "
                   "exposure (RgbdFrame::exposure_s > 0); not waited for");
  p.pose_topic = DeclareParam("pose_topic", kDefaults.pose_topic, "", "geometry_msgs/PoseStamped");
  p.ar_topic = DeclareParam("ar_topic", kDefaults.ar_topic, "", "AR frames");
  p.camera_frame =
      DeclareParam("camera_frame", kDefaults.camera_frame, "", "frame_id of the images");
  p.world_frame = DeclareParam("world_frame", kDefaults.world_frame, "", "frame_id of the poses");
  p.publish_frames = DeclareParam("publish_frames", kDefaults.publish_frames, "",
                                  "publish frames (input 'frame')");
  p.publish_poses =
      DeclareParam("publish_poses", kDefaults.publish_poses, "", "publish poses (input 'pose')");
  p.publish_ar =
      DeclareParam("publish_ar", kDefaults.publish_ar, "", "publish AR frames (input 'ar')");
  p.wait_for_subscribers_s = DeclareParam(
      "wait_for_subscribers_s", kDefaults.wait_for_subscribers_s, "s",
      "before the first message, wait this long for a subscriber on every topic, and (reliable) "
      "for it to acknowledge each topic's first message; 0 = do not wait");
  p.flush_s = DeclareParam(
      "flush_s", kDefaults.flush_s, "s",
      "at the end, wait this long for reliable subscribers to acknowledge every message");
  if (p.reliability != "reliable" && p.reliability != "best_effort") {
    ThrowParamError("reliability",
                    "must be 'reliable' or 'best_effort', got '" + p.reliability + "'");
  }
  if (p.depth < 0 || p.depth > 100000) ThrowParamError("depth", "must be 0 (keep all) .. 100000");
  if (p.domain_id < 0 || p.domain_id > 232) ThrowParamError("domain_id", "must be 0 .. 232");
  if (!(p.lease_s >= 0.5) || !std::isfinite(p.lease_s))
    ThrowParamError("lease_s", "must be >= 0.5");
  if (!(p.wait_for_subscribers_s >= 0)) ThrowParamError("wait_for_subscribers_s", "must be >= 0");
  if (!(p.flush_s >= 0)) ThrowParamError("flush_s", "must be >= 0");
  if (!p.publish_frames && !p.publish_poses && !p.publish_ar) {
    ThrowParamError("publish_frames",
                    "nothing to publish: set publish_frames, publish_poses or publish_ar");
  }
  if (p.publish_frames) {
    DeclareInput<msgs::RgbdFrame>(
        "frame", [this](const auto& m) { OnFrame(m); }, "frames to publish",
        graph::QueuePolicy::Blocking(8));
  }
  if (p.publish_poses) {
    DeclareInput<msgs::PoseStamped>(
        "pose", [this](const auto& m) { OnPose(m); }, "poses to publish",
        graph::QueuePolicy::Blocking(8));
  }
  if (p.publish_ar) {
    DeclareInput<msgs::ImageMsg>(
        "ar", [this](const auto& m) { OnAr(m); }, "AR frames to publish",
        graph::QueuePolicy::Blocking(8));
  }
}

void DdsPublisherNode::Start() {
  const auto& p = params_;
  io::DdsQos qos;
  qos.reliable = p.reliability == "reliable";
  qos.depth = static_cast<int>(p.depth);
  qos.transient_local = p.durability == "transient_local";
  qos.lease_s = p.lease_s;
  dds_ = std::make_unique<io::DdsPublisher>(static_cast<int>(p.domain_id), qos);
  if (const std::string z = io::Describe(dds_->zombies_removed()); !z.empty()) {
    std::cerr << "relume: " << Context() << ": " << z << "\n";
  }
  if (p.publish_frames) {
    dds_->AddTopic(p.color_topic, io::DdsKind::kImage);
    dds_->AddTopic(p.depth_topic, io::DdsKind::kImage);
    dds_->AddTopic(p.info_topic, io::DdsKind::kCameraInfo);
    dds_->AddTopic(p.exposure_topic, io::DdsKind::kExposure, false);
  }
  if (p.publish_poses) dds_->AddTopic(p.pose_topic, io::DdsKind::kPose);
  if (p.publish_ar) dds_->AddTopic(p.ar_topic, io::DdsKind::kImage);
}

void DdsPublisherNode::WaitOnce() {
  if (waited_) return;
  waited_ = true;
  if (params_.wait_for_subscribers_s <= 0) return;
  if (!dds_->WaitForReaders(1, Ms(params_.wait_for_subscribers_s))) {
    throw std::runtime_error("no subscriber on every topic after " +
                             std::to_string(params_.wait_for_subscribers_s) +
                             " s (wait_for_subscribers_s)");
  }
}

void DdsPublisherNode::AckFirst(const std::string& topic) {
  if (params_.wait_for_subscribers_s <= 0 || params_.reliability != "reliable") return;
  if (!acked_.insert(topic).second) return;
  if (!dds_->Flush(topic, Ms(params_.wait_for_subscribers_s))) {
    throw std::runtime_error("the subscriber on '" + topic + "' did not acknowledge its first " +
                             "message within " + std::to_string(params_.wait_for_subscribers_s) +
                             " s (wait_for_subscribers_s)");
  }
}

void DdsPublisherNode::PublishExposure(int64_t stamp_ns, double exposure_s) {
  const auto& p = params_;
  const bool first =
      !exposure_acked_ && p.wait_for_subscribers_s > 0 && p.reliability == "reliable";
  exposure_acked_ = true;
  // Matched before the first is written, so that a volatile reader gets it too.
  const bool read = first && dds_->WaitForReader(p.exposure_topic, 1,
                                                 Ms(std::min(p.wait_for_subscribers_s, p.lease_s)));
  if (first && !read) {
    std::cerr << "relume: " << Context() << ": no subscriber reads '" << p.exposure_topic
              << "'; exposures go to any that comes later\n";
  }
  dds_->Publish(p.exposure_topic, io::DdsExposureSample{stamp_ns, p.camera_frame, exposure_s});
  if (read && !dds_->Flush(p.exposure_topic, Ms(p.wait_for_subscribers_s))) {
    throw std::runtime_error("the subscriber on '" + p.exposure_topic +
                             "' did not acknowledge the first exposure within " +
                             std::to_string(p.wait_for_subscribers_s) +
                             " s (wait_for_subscribers_s)");
  }
}

void DdsPublisherNode::OnFrame(const std::shared_ptr<const msgs::RgbdFrame>& frame) {
  if (!frame->calibration) throw std::runtime_error("frame without calibration");
  WaitOnce();
  const int64_t t = frame->header.stamp_ns;
  const std::string& id = params_.camera_frame;
  // Before the colour, which a subscriber then holds until its exposure has come. 0 is "not
  // reported"; anything else but a positive time is refused.
  if (frame->exposure_s != 0) PublishExposure(t, frame->exposure_s);
  dds_->Publish(params_.color_topic,
                io::DdsImageSample{t, id, io::RosImageFromBgr8(frame->color_bgr8)});
  if (!frame->depth_raw.empty()) {
    // Millimetres already: 16UC1, as ROS 2 depth drivers send it; else metres, exactly.
    const double scale = frame->calibration->depth_scale;
    const cv::Mat& depth_raw = registrar_.InColor(frame->depth_raw, *frame->calibration);
    io::RosImageData depth = scale == 1000.0 ? io::RosImageFromMillimetres(depth_raw)
                                             : io::RosImageFromDepth(depth_raw, scale);
    // At its own instant, where the log gives one: a tracker moves its pose there.
    dds_->Publish(params_.depth_topic,
                  io::DdsImageSample{frame->depth_stamp_ns.value_or(t), id, std::move(depth)});
  }
  dds_->Publish(
      params_.info_topic,
      io::DdsCameraInfoSample{t, id, io::CameraInfoFromIntrinsics(frame->calibration->intrinsics)});
  AckFirst(params_.color_topic);
  if (!frame->depth_raw.empty()) AckFirst(params_.depth_topic);
  AckFirst(params_.info_topic);
  ++frames_;
}

void DdsPublisherNode::OnPose(const std::shared_ptr<const msgs::PoseStamped>& pose) {
  if (pose->status != msgs::TrackingStatus::kOk) return;
  WaitOnce();
  dds_->Publish(params_.pose_topic, io::DdsPoseSample{pose->header.stamp_ns, params_.world_frame,
                                                      pose->world_from_camera});
  AckFirst(params_.pose_topic);
  ++poses_;
}

void DdsPublisherNode::OnAr(const std::shared_ptr<const msgs::ImageMsg>& image) {
  if (image->image.empty() || image->encoding != msgs::ImageEncoding::kBgr8) return;
  WaitOnce();
  dds_->Publish(params_.ar_topic, io::DdsImageSample{image->header.stamp_ns, params_.camera_frame,
                                                     io::RosImageFromBgr8(image->image)});
  AckFirst(params_.ar_topic);
  ++images_;
}

void DdsPublisherNode::OnEndOfStream() {
  const bool acked = params_.reliability != "reliable" || dds_->Flush(Ms(params_.flush_s));
  std::cerr << "relume: " << Context() << ": published " << frames_ << " frames, " << poses_
            << " poses and " << images_ << " AR frames"
            << (acked ? "" : "; some were not acknowledged within flush_s") << "\n";
}

}  // namespace relume::nodes

RELUME_REGISTER_NODE(relume::nodes::DdsPublisherNode, "dds_publisher",
                     "Publishes frames, poses and AR frames as ROS 2 topics over Fast DDS")
