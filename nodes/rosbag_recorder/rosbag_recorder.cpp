#include "nodes/rosbag_recorder/rosbag_recorder.h"

#include <cmath>
#include <iostream>

#include "lib/core/camera_response.h"
#include "lib/graph/node_registry.h"

namespace relume::nodes {
namespace {
const RosbagRecorderParams kDefaults;

// What an ImageMsg becomes on a bag topic: display images as they are, linear colour through
// the sRGB curve (rqt and RViz show 8-bit and single-channel float images, not 32FC3).
io::RosImageData ToRos(const msgs::ImageMsg& m) {
  switch (m.encoding) {
    case msgs::ImageEncoding::kBgr8:
      return io::RosImageFromBgr8(m.image);
    case msgs::ImageEncoding::kMono8:
      return io::RosImageFromMono8(m.image);
    case msgs::ImageEncoding::kMono32F:
      return io::RosImageFromMono32F(m.image);
    case msgs::ImageEncoding::kBgrLinear32F: {
      static const core::CameraResponse srgb = core::CameraResponse::Srgb();
      cv::Mat bgr(m.image.size(), CV_8UC3);
      for (int r = 0; r < bgr.rows; ++r) {
        const cv::Vec3f* in = m.image.ptr<cv::Vec3f>(r);
        cv::Vec3b* o = bgr.ptr<cv::Vec3b>(r);
        for (int c = 0; c < bgr.cols; ++c) {
          for (int ch = 0; ch < 3; ++ch) {
            const float v = in[c][ch];
            o[c][ch] = std::isfinite(v) ? srgb.ToCode(std::max(v, 0.0f)) : 0;
          }
        }
      }
      return io::RosImageFromBgr8(bgr);
    }
  }
  throw std::runtime_error("unknown image encoding");
}
}  // namespace

RosbagRecorder::RosbagRecorder(const graph::NodeConfig& config) : Node(config) {
  auto& p = params_;
  out_ = DeclareRequiredParam<std::string>("out", "", "bag file to create (replaced if it exists)");
  p.color_topic = DeclareParam("color_topic", kDefaults.color_topic, "", "colour images");
  p.depth_topic = DeclareParam("depth_topic", kDefaults.depth_topic, "", "depth images");
  p.info_topic = DeclareParam("info_topic", kDefaults.info_topic, "", "camera info, one per frame");
  p.exposure_topic =
      DeclareParam("exposure_topic", kDefaults.exposure_topic, "",
                   "relume_msgs/FrameExposure, for each frame whose camera reported its "
                   "exposure (RgbdFrame::exposure_s > 0)");
  p.pose_topic = DeclareParam("pose_topic", kDefaults.pose_topic, "", "geometry_msgs/PoseStamped");
  p.world_frame = DeclareParam("world_frame", kDefaults.world_frame, "", "tf parent of the camera");
  p.camera_frame =
      DeclareParam("camera_frame", kDefaults.camera_frame, "", "frame_id of the images, tf child");
  p.record_poses =
      DeclareParam("record_poses", kDefaults.record_poses, "", "record the pose stream too");
  p.record_ar = DeclareParam("record_ar", kDefaults.record_ar, "", "record AR frames (input 'ar')");
  p.ar_topic = DeclareParam("ar_topic", kDefaults.ar_topic, "", "AR frames");
  p.record_feedback = DeclareParam("record_feedback", kDefaults.record_feedback, "",
                                   "record the live feedback (input 'feedback')");
  p.feedback_topic =
      DeclareParam("feedback_topic", kDefaults.feedback_topic, "", "live feedback images");
  // A recorder that drops frames is no recorder: its queues block even in realtime mode.
  DeclareInput<msgs::RgbdFrame>(
      "frame", [this](const auto& m) { OnFrame(m); }, "frames to write",
      graph::QueuePolicy::Blocking(8));
  if (p.record_poses) {
    DeclareInput<msgs::PoseStamped>(
        "pose", [this](const auto& m) { OnPose(m); }, "poses to write",
        graph::QueuePolicy::Blocking(8));
  }
  if (p.record_ar) {
    DeclareInput<msgs::ImageMsg>(
        "ar", [this](const auto& m) { OnImage(params_.ar_topic, m); }, "AR frames to write",
        graph::QueuePolicy::Blocking(8));
  }
  if (p.record_feedback) {
    DeclareInput<msgs::ImageMsg>(
        "feedback", [this](const auto& m) { OnImage(params_.feedback_topic, m); },
        "feedback images to write", graph::QueuePolicy::Blocking(8));
  }
  if (out_.empty() && !config.describe_only) ThrowParamError("out", "must not be empty");
  for (const auto& [name, topic] : {std::pair{"color_topic", p.color_topic},
                                    {"depth_topic", p.depth_topic},
                                    {"info_topic", p.info_topic},
                                    {"exposure_topic", p.exposure_topic},
                                    {"pose_topic", p.pose_topic},
                                    {"ar_topic", p.ar_topic},
                                    {"feedback_topic", p.feedback_topic}}) {
    if (topic.empty() || topic[0] != '/')
      ThrowParamError(name, "must be a topic name starting with '/'");
  }
}

void RosbagRecorder::Start() {
  writer_ = std::make_unique<io::RosbagWriter>(out_);
}

void RosbagRecorder::OnFrame(const std::shared_ptr<const msgs::RgbdFrame>& frame) {
  if (!frame->calibration) throw std::runtime_error("frame without calibration");
  const int64_t t = frame->header.stamp_ns;
  writer_->WriteImage(params_.color_topic, t, params_.camera_frame,
                      io::RosImageFromBgr8(frame->color_bgr8));
  if (!frame->depth_raw.empty()) {
    writer_->WriteImage(
        params_.depth_topic, frame->depth_stamp_ns.value_or(t), params_.camera_frame,
        io::RosImageFromDepth(registrar_.InColor(frame->depth_raw, *frame->calibration),
                              frame->calibration->depth_scale));
  }
  writer_->WriteCameraInfo(params_.info_topic, t, params_.camera_frame,
                           frame->calibration->intrinsics);
  // 0 is "not reported"; anything else but a positive time is refused by the writer.
  if (frame->exposure_s != 0) {
    writer_->WriteExposure(params_.exposure_topic, t, params_.camera_frame, frame->exposure_s);
  }
  ++frames_;
}

void RosbagRecorder::OnPose(const std::shared_ptr<const msgs::PoseStamped>& pose) {
  if (pose->status != msgs::TrackingStatus::kOk) return;
  const int64_t t = pose->header.stamp_ns;
  writer_->WritePose(params_.pose_topic, t, params_.world_frame, pose->world_from_camera);
  writer_->WriteTf(t, params_.world_frame, params_.camera_frame, pose->world_from_camera);
  ++poses_;
}

void RosbagRecorder::OnImage(const std::string& topic,
                             const std::shared_ptr<const msgs::ImageMsg>& image) {
  if (image->image.empty()) return;
  writer_->WriteImage(topic, image->header.stamp_ns, params_.camera_frame, ToRos(*image));
  ++images_;
}

void RosbagRecorder::OnEndOfStream() {
  writer_->Close();
  std::cerr << "relume: " << Context() << ": wrote " << frames_ << " frames, " << poses_
            << " poses and " << images_ << " images to " << out_ << "\n";
}

}  // namespace relume::nodes

RELUME_REGISTER_NODE(relume::nodes::RosbagRecorder, "rosbag_recorder",
                     "Writes frames, poses, AR frames and feedback to a ROS 1 bag")
