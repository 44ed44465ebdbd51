#pragma once
// rosbag_replay: plays a ROS 1 bag's RGB-D stream into the graph, as dataset_replay plays a
// folder (built when Debian's ROS bag libraries are found). The defaults are the TUM RGB-D
// bags' topics, so a TUM .bag replays as it is.
//
//   outputs:  frame : RgbdFrame     colour + paired depth, stamped with the colour stamp, with
//                                   the exposure message of that stamp where there is one
//             pose  : PoseStamped   the colour camera's pose at the frame's stamp (the
//                                   bag's, carried by the calibration's tracked_from_color);
//                                   status kUninitialized where the bag has none (one per frame)
//   parameters:
//     bag : string (required)  ROS 1 bag file
//     calibration : string = ""  calibration file; empty = from the CameraInfo topic
//     color_topic : string = "/camera/rgb/image_color"  sensor_msgs/Image or CompressedImage
//     depth_topic : string = "/camera/depth/image"  Image (16UC1 mm, 32FC1 m) or compressedDepth
//     info_topic : string = "/camera/rgb/camera_info"  sensor_msgs/CameraInfo
//     pose_topic : string = ""  geometry_msgs/PoseStamped; empty = poses from /tf and /tf_static
//     exposure_topic : string = "/camera/rgb/exposure"  relume_msgs/FrameExposure, each frame's
//       reported exposure (RgbdFrame::exposure_s) where the bag has one; empty = none read
//     world_frame : string = "world"  tf frame the poses are in
//     camera_frame : string = ""  tf frame of the camera; empty = the colour images' frame_id
//     on_bad_frame : string = "skip"  'skip' (report and go on) or 'stop' (fail)
//     start : int = 0 [frames]  first frame index
//     end : int = -1 [frames]  one past the last frame; -1 = all
//     rate : double = 1 [x]  realtime pacing factor on the bag's stamps (2 = twice as fast)
//     max_difference_s : double = 0.02 [s]  colour/depth/pose association tolerance

#include <memory>

#include "lib/graph/node.h"
#include "lib/io/rosbag_log.h"
#include "msgs/pose_stamped.h"
#include "msgs/rgbd_frame.h"

namespace relume::nodes {

struct RosbagReplayParams {
  std::string calibration;  // "" = from the CameraInfo topic
  io::RosbagTopics topics;
  std::string on_bad_frame = "skip";
  int64_t start = 0, end = -1;
  double rate = 1.0;
  double max_difference_s = io::kAssociationToleranceS;
};

class RosbagReplay : public graph::Node {
 public:
  explicit RosbagReplay(const graph::NodeConfig& config);
  void Start() override;
  bool Tick() override;

 private:
  bool Finish();  // reports what was skipped; false
  std::string bag_;
  RosbagReplayParams params_;
  graph::OutputPort<msgs::RgbdFrame>& frame_out_;
  graph::OutputPort<msgs::PoseStamped>& pose_out_;

  std::unique_ptr<io::RosbagReader> reader_;
  std::shared_ptr<const core::CameraCalibration> calibration_;
  size_t index_ = 0;  // frames read, good or bad
  uint64_t seq_ = 0, bad_frames_ = 0, depth_dropped_ = 0;
  std::chrono::steady_clock::time_point t0_;
  int64_t first_stamp_ns_ = -1;
};

}  // namespace relume::nodes
