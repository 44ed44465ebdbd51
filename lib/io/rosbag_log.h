#pragma once
// ROS 1 bags, through Debian's rosbag_storage and tf2 (built when RELUME_WITH_ROSBAG).
//
// RosbagReader plays an RGB-D log: sensor_msgs/Image or CompressedImage colour and depth, paired
// by header stamp as OpenRgbdDataset pairs a TUM folder's lists (greedy nearest within
// max_difference_s, each message used once); the first sensor_msgs/CameraInfo; and the camera's
// pose per frame, from a geometry_msgs/PoseStamped topic or from tf2_msgs/TFMessage on /tf and
// /tf_static through tf2's BufferCore (chains of frames, interpolated at the frame's stamp). The
// defaults are the TUM RGB-D bags' topics, so that those replay as they are.
//
// A camera's reported exposure travels beside its colour images as relume_msgs/FrameExposure of
// the same stamp (ROS has no standard message for it).
//
// RosbagWriter records relume's streams as the same message types.
//
// Every error names the bag and, where one is at fault, the topic and the message's index on
// it (0-based, in the bag's order).

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "lib/io/rgbd_dataset.h"
#include "lib/io/ros_image.h"

namespace relume::io {

class RosbagError : public DatasetError {
 public:
  using DatasetError::DatasetError;
};

struct RosbagTopics {
  std::string color = "/camera/rgb/image_color";
  std::string depth = "/camera/depth/image";
  std::string info = "/camera/rgb/camera_info";
  std::string pose;  // geometry_msgs/PoseStamped; "" = poses from /tf and /tf_static
  std::string world_frame = "world";
  std::string camera_frame;  // "" = the colour images' header.frame_id
  // relume_msgs/FrameExposure (lib/io/ros1_frame_exposure.h), stamped as its colour image; a
  // topic the bag lacks gives no exposures; "" = none read.
  std::string exposure = "/camera/rgb/exposure";
};

struct BagFrame {
  int64_t stamp_ns = 0;        // the colour message's header stamp
  std::string frame_id;        // the colour message's
  cv::Mat color_bgr8;          // CV_8UC3
  cv::Mat depth_raw;           // CV_16UC1, 1/depth_scale m
  int64_t depth_stamp_ns = 0;  // the depth message's header stamp
  std::optional<Eigen::Isometry3d> world_from_camera;
  double exposure_s = 0;  // from the exposure topic's message of the colour's stamp; 0 = none
  size_t color_index = 0, depth_index = 0;  // on their topics
  size_t depth_out_of_range = 0;            // readings past the 16-bit range, dropped
};

class RosbagReader {
 public:
  // Opens the bag and indexes it (one pass): pairs colour with depth, reads the poses and the
  // first CameraInfo. Throws RosbagError for a bag that cannot be read (a bag cut short has no
  // index), a topic that is missing or of the wrong type, a colour topic no depth message pairs
  // with, or a bad CameraInfo or pose message.
  RosbagReader(const std::string& path, const RosbagTopics& topics,
               double max_difference_s = kAssociationToleranceS);
  ~RosbagReader();

  const std::string& path() const;
  size_t frames() const;  // paired colour and depth messages
  // The first CameraInfo on topics.info; none when the topic is absent or empty.
  const std::optional<RosCameraInfo>& camera_info() const;
  // The depth topic's encoding ("16UC1", "32FC1", or the compressed format), from its first
  // message.
  const std::string& depth_encoding() const;
  // Frames whose colour stamp has an exposure message.
  size_t frames_with_exposure() const;
  // Frames with a pose, and, when some have none, why the first of them had none.
  size_t frames_with_pose() const;
  const std::string& first_pose_failure() const;

  // Decodes the next paired frame, in stamp order, to width x height (checked); nullopt after
  // the last. A bad message throws RosbagError naming it; the reader then goes on with the next
  // frame, so a caller may skip it.
  std::optional<BagFrame> Next(double depth_scale, int width, int height);
  // Starts over at the first frame.
  void Rewind();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

class RosbagWriter {
 public:
  // Creates (or replaces) the bag; throws RosbagError naming it on failure.
  explicit RosbagWriter(const std::string& path);
  ~RosbagWriter();

  void WriteImage(const std::string& topic, int64_t stamp_ns, const std::string& frame_id,
                  const RosImageData& image);
  void WriteCameraInfo(const std::string& topic, int64_t stamp_ns, const std::string& frame_id,
                       const core::CameraIntrinsics& intrinsics);
  void WritePose(const std::string& topic, int64_t stamp_ns, const std::string& world_frame,
                 const Eigen::Isometry3d& world_from_camera);
  // relume_msgs/FrameExposure; exposure_s must be finite and > 0 (RosbagError otherwise).
  void WriteExposure(const std::string& topic, int64_t stamp_ns, const std::string& frame_id,
                     double exposure_s);
  // One transform on /tf: parent_from_child.
  void WriteTf(int64_t stamp_ns, const std::string& parent, const std::string& child,
               const Eigen::Isometry3d& parent_from_child);
  // Writes the index; a bag is readable only once closed. The destructor closes too.
  void Close();
  uint64_t messages() const { return messages_; }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  std::string path_;
  uint64_t messages_ = 0;
};

}  // namespace relume::io
