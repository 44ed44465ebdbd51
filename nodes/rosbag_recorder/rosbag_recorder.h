#pragma once
// rosbag_recorder: writes relume's streams to a ROS 1 bag (built when Debian's ROS bag libraries
// are found), so that a ROS user opens them in rqt_bag, rqt_image_view or RViz, and rosbag_replay
// plays the frames back bit for bit. Frames go out as sensor_msgs/Image (colour bgr8, depth
// 32FC1 metres, NaN where there is no reading) with a sensor_msgs/CameraInfo each, and the
// exposure a camera reported as relume_msgs/FrameExposure (lib/io/ros1_frame_exposure.h); poses as
// geometry_msgs/PoseStamped and as world_frame -> camera_frame on /tf; AR frames as bgr8; the
// linear live feedback sRGB-encoded to bgr8 (NaN, no estimate, as black). A depth camera's own
// maps (CameraCalibration::depth_camera) are registered to colour first: both images go out in
// camera_frame, with the colour camera's CameraInfo.
//
//   inputs:   frame    : RgbdFrame     [blocking(8)] every frame is written
//             pose     : PoseStamped   [blocking(8)] only with record_poses; status ok only
//             ar       : ImageMsg      [blocking(8)] only with record_ar
//             feedback : ImageMsg      [blocking(8)] only with record_feedback
//   parameters:
//     out : string (required)  bag file to create (replaced if it exists)
//     color_topic : string = "/camera/rgb/image_color"  colour images
//     depth_topic : string = "/camera/depth/image"  depth images
//     info_topic : string = "/camera/rgb/camera_info"  camera info, one per frame
//     exposure_topic : string = "/camera/rgb/exposure"  relume_msgs/FrameExposure, for each
//                      frame whose camera reported its exposure (RgbdFrame::exposure_s > 0)
//     pose_topic : string = "/relume/pose"  geometry_msgs/PoseStamped
//     world_frame : string = "world"  tf parent of the camera
//     camera_frame : string = "camera"  frame_id of the images, tf child
//     record_poses : bool = true  record the pose stream too
//     record_ar : bool = false  record AR frames (input 'ar')
//     ar_topic : string = "/relume/ar"  AR frames
//     record_feedback : bool = false  record the live feedback (input 'feedback')
//     feedback_topic : string = "/relume/feedback"  live feedback images

#include <memory>

#include "lib/geometry/depth_registration.h"
#include "lib/graph/node.h"
#include "lib/io/rosbag_log.h"
#include "msgs/image_msg.h"
#include "msgs/pose_stamped.h"
#include "msgs/rgbd_frame.h"

namespace relume::nodes {

struct RosbagRecorderParams {
  std::string color_topic = "/camera/rgb/image_color";
  std::string depth_topic = "/camera/depth/image";
  std::string info_topic = "/camera/rgb/camera_info";
  std::string exposure_topic = "/camera/rgb/exposure";
  std::string pose_topic = "/relume/pose";
  std::string world_frame = "world";
  std::string camera_frame = "camera";
  bool record_poses = true;
  bool record_ar = false;
  std::string ar_topic = "/relume/ar";
  bool record_feedback = false;
  std::string feedback_topic = "/relume/feedback";
};

class RosbagRecorder : public graph::Node {
 public:
  explicit RosbagRecorder(const graph::NodeConfig& config);
  void Start() override;
  void OnEndOfStream() override;

 private:
  geometry::DepthRegistrar registrar_;
  void OnFrame(const std::shared_ptr<const msgs::RgbdFrame>& frame);
  void OnPose(const std::shared_ptr<const msgs::PoseStamped>& pose);
  void OnImage(const std::string& topic, const std::shared_ptr<const msgs::ImageMsg>& image);

  std::string out_;
  RosbagRecorderParams params_;
  std::unique_ptr<io::RosbagWriter> writer_;
  uint64_t frames_ = 0, poses_ = 0, images_ = 0;
};

}  // namespace relume::nodes
