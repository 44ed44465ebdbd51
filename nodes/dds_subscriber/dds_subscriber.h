#pragma once
// dds_subscriber: receives ROS 2 topics over Fast DDS into the graph (built when Fast DDS and
// fastddsgen are found): sensor_msgs/Image colour (rgb8, bgr8, rgba8, bgra8, mono8) and depth
// (16UC1 mm, 32FC1 m), the first sensor_msgs/CameraInfo as the calibration when none is given,
// and geometry_msgs/PoseStamped poses, paired by stamp (lib/io/stamp_pairer.h). It feeds from a
// dds_publisher in another relume process, or from a ROS 2 camera driver directly.
//
// A subscriber started first waits for a publisher. Once one has matched, losing every
// publisher (a killed process is noticed after the publisher's lease_s) ends the stream: with
// on_publisher_lost 'stop' it is an error (exit code 1) if fewer than `frames` frames came, and
// the end of the stream otherwise; with 'wait' it waits wait_for_publisher_s for one to return.
//
//   outputs:  frame : RgbdFrame     colour + paired depth, stamped with the colour stamp (the
//                                   depth's own in depth_stamp_ns), with the exposure of that
//                                   stamp where one came
//             pose  : PoseStamped   the pose of the frame's stamp, the colour camera's (the
//                                   calibration file's tracked_from_color applied); status
//                                   kUninitialized where none came (one per frame)
//   parameters:
//     domain_id : int = 0  DDS domain (ROS_DOMAIN_ID)
//     reliability : string = "reliable"  'reliable' or 'best_effort'
//     depth : int = 10  history depth (KEEP_LAST); 0 = KEEP_ALL
//     durability : string = "volatile"  'volatile' (ROS 2's default) or 'transient_local' (ask
//       for what the writer kept)
//     lease_s : double = 5 [s]  liveliness lease of this participant
//     color_topic : string = "/camera/rgb/image_color"  colour images
//     depth_topic : string = "/camera/depth/image"  depth images
//     info_topic : string = "/camera/rgb/camera_info"  camera info
//     exposure_topic : string = "/camera/rgb/exposure"  relume_msgs/FrameExposure: each frame's
//       reported exposure (RgbdFrame::exposure_s), of its colour's stamp; empty = none
//     pose_topic : string = "/camera/pose"  geometry_msgs/PoseStamped; empty = no poses
//     calibration : string = ""  calibration file; empty = from the camera info
//     frames : int = 0  end after this many frames; 0 = when the publisher leaves
//     wait_for_publisher_s : double = 30 [s]  how long to wait for a publisher; 0 = forever
//     on_publisher_lost : string = "stop"  'stop' (end; an error before `frames` frames) or
//       'wait' (wait wait_for_publisher_s for one to return)
//     max_difference_s : double = 0.02 [s]  colour/depth/pose association tolerance
//     max_held : int = 64  messages held for pairing; beyond, the oldest are dropped (counted)

#include <memory>

#include "lib/graph/node.h"
#include "lib/io/dds_bridge.h"
#include "lib/io/stamp_pairer.h"
#include "msgs/pose_stamped.h"
#include "msgs/rgbd_frame.h"

namespace relume::nodes {

struct DdsSubscriberParams {
  int64_t domain_id = 0;
  std::string reliability = "reliable";
  int64_t depth = 10;
  std::string durability = "volatile";
  double lease_s = io::DdsQos{}.lease_s;
  std::string color_topic = "/camera/rgb/image_color";
  std::string depth_topic = "/camera/depth/image";
  std::string info_topic = "/camera/rgb/camera_info";
  std::string exposure_topic = "/camera/rgb/exposure";
  std::string pose_topic = "/camera/pose";
  std::string calibration;
  int64_t frames = 0;
  double wait_for_publisher_s = 30;
  std::string on_publisher_lost = "stop";
  double max_difference_s = 0.02;
  int64_t max_held = 64;
};

// One image as received: its payload and how long it took to come.
struct DdsReceivedImage {
  io::RosImageData image;
  double transit_ms = 0;
};

class DdsSubscriberNode : public graph::Node {
 public:
  explicit DdsSubscriberNode(const graph::NodeConfig& config);
  void Start() override;
  bool Tick() override;

 private:
  void Receive(io::DdsReceived r);
  using Pairer = io::StampPairer<DdsReceivedImage, DdsReceivedImage>;
  bool Emit();  // publishes one settled frame, if any (none before a calibration is known)
  void PublishFrame(Pairer::Frame& f);
  bool Finish(const std::string& why);

  DdsSubscriberParams params_;
  graph::OutputPort<msgs::RgbdFrame>& frame_out_;
  graph::OutputPort<msgs::PoseStamped>& pose_out_;
  std::unique_ptr<io::DdsSubscriber> dds_;
  Pairer pairer_;
  std::shared_ptr<const core::CameraCalibration> calibration_;
  std::chrono::steady_clock::time_point waiting_since_;
  bool had_publisher_ = false;
  uint64_t seq_ = 0, bad_frames_ = 0;
  std::vector<double> transit_ms_;  // per frame: its slowest part
};

}  // namespace relume::nodes
