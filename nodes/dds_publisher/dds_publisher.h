#pragma once
// dds_publisher: publishes relume's streams as ROS 2 topics over Fast DDS (built when Fast DDS and
// fastddsgen are found), so that another relume process, on this machine or another, or any
// ROS 2 tool, receives them. Frames go out as sensor_msgs/Image (colour bgr8; depth 32FC1
// metres, NaN where there is no reading, or 16UC1 millimetres when the calibration's depth_scale
// is 1000) with a sensor_msgs/CameraInfo each, and the exposure a camera reported as
// relume_msgs/FrameExposure (msgs/ros2); poses as geometry_msgs/PoseStamped; AR frames as bgr8.
// Each image carries its own stamp: a depth taken apart from its colour (RgbdFrame::
// depth_stamp_ns) keeps its instant, as in a ROS log.
// A depth camera's own maps (CameraCalibration::depth_camera) are registered to colour first, so
// that both images match the one CameraInfo. Topic names are ROS names; on the wire they are
// prefixed "rt".
//
//   inputs:   frame : RgbdFrame     [blocking(8)] only with publish_frames
//             pose  : PoseStamped   [blocking(8)] only with publish_poses; status ok only
//             ar    : ImageMsg      [blocking(8)] only with publish_ar
//   parameters:
//     domain_id : int = 0  DDS domain (ROS_DOMAIN_ID)
//     reliability : string = "reliable"  'reliable' or 'best_effort'
//     depth : int = 10  history depth (KEEP_LAST); 0 = KEEP_ALL
//     durability : string = "transient_local"  'transient_local' (keep the last `depth` for
//       late readers) or 'volatile'
//     lease_s : double = 5 [s]  liveliness lease: a killed peer is noticed after this
//     color_topic : string = "/camera/rgb/image_color"  colour images
//     depth_topic : string = "/camera/depth/image"  depth images
//     info_topic : string = "/camera/rgb/camera_info"  camera info, one per frame
//     exposure_topic : string = "/camera/rgb/exposure"  relume_msgs/FrameExposure, before each
//       frame whose camera reported its exposure (RgbdFrame::exposure_s > 0); not waited for
//     pose_topic : string = "/camera/pose"  geometry_msgs/PoseStamped
//     ar_topic : string = "/relume/ar"  AR frames
//     camera_frame : string = "camera"  frame_id of the images
//     world_frame : string = "world"  frame_id of the poses
//     publish_frames : bool = true  publish frames (input 'frame')
//     publish_poses : bool = true  publish poses (input 'pose')
//     publish_ar : bool = false  publish AR frames (input 'ar')
//     wait_for_subscribers_s : double = 0 [s]  before the first message, wait this long for a
//       subscriber on every topic, and (reliable) for it to acknowledge each topic's first
//       message; 0 = do not wait
//     flush_s : double = 5 [s]  at the end, wait this long for reliable subscribers to
//       acknowledge every message

#include <memory>
#include <set>

#include "lib/geometry/depth_registration.h"
#include "lib/graph/node.h"
#include "lib/io/dds_bridge.h"
#include "msgs/image_msg.h"
#include "msgs/pose_stamped.h"
#include "msgs/rgbd_frame.h"

namespace relume::nodes {

struct DdsPublisherParams {
  int64_t domain_id = 0;
  std::string reliability = "reliable";
  int64_t depth = 10;
  std::string durability = "transient_local";
  double lease_s = io::DdsQos{}.lease_s;
  std::string color_topic = "/camera/rgb/image_color";
  std::string depth_topic = "/camera/depth/image";
  std::string info_topic = "/camera/rgb/camera_info";
  std::string exposure_topic = "/camera/rgb/exposure";
  std::string pose_topic = "/camera/pose";
  std::string ar_topic = "/relume/ar";
  std::string camera_frame = "camera";
  std::string world_frame = "world";
  bool publish_frames = true;
  bool publish_poses = true;
  bool publish_ar = false;
  double wait_for_subscribers_s = 0;
  double flush_s = 5;
};

class DdsPublisherNode : public graph::Node {
 public:
  explicit DdsPublisherNode(const graph::NodeConfig& config);
  void Start() override;
  void OnEndOfStream() override;

 private:
  geometry::DepthRegistrar registrar_;
  void WaitOnce();
  // After a topic's first message: a reader the writer has matched may not have matched the
  // writer yet, and a KEEP_LAST history overwrites what it has not acknowledged (two-process
  // runs under load lost their first frame or two that way).
  void AckFirst(const std::string& topic);
  // Before the frame's colour. A subscriber holds colours for their exposures only once it has
  // seen one, so the first is acknowledged before its colour is written (it came after its
  // frame in one CI run). A reader of it is waited for only as long as a peer takes to announce
  // itself (its lease), since a ROS 2 tool that shows the images reads none.
  void PublishExposure(int64_t stamp_ns, double exposure_s);
  void OnFrame(const std::shared_ptr<const msgs::RgbdFrame>& frame);
  void OnPose(const std::shared_ptr<const msgs::PoseStamped>& pose);
  void OnAr(const std::shared_ptr<const msgs::ImageMsg>& image);

  DdsPublisherParams params_;
  std::unique_ptr<io::DdsPublisher> dds_;
  bool waited_ = false;
  std::set<std::string> acked_;
  bool exposure_acked_ = false;
  uint64_t frames_ = 0, poses_ = 0, images_ = 0;
};

}  // namespace relume::nodes
