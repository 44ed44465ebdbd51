#pragma once
// The payloads of ROS's sensor_msgs/Image, sensor_msgs/CompressedImage and sensor_msgs/CameraInfo,
// turned into relume's frame types and back. No ROS header is needed here, so the decoding is
// built, tested and fuzzed everywhere; lib/io/rosbag_log.h feeds it from bags.
//
// Depth follows REP 118: 16UC1 (and mono16) in millimetres, 32FC1 in metres; 0, NaN and Inf are
// no reading. relume's depth_raw holds 1/depth_scale metres in 16 bits, so a depth beyond
// 65535 / depth_scale metres is no reading either (counted, never wrapped).

#include <array>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "lib/core/camera_calibration.h"

namespace relume::io {

// What is wrong with one message's payload; the caller adds the bag, topic and message index.
class RosImageError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// sensor_msgs/Image's fields, viewing the message's data.
struct RosImageView {
  uint32_t height = 0;
  uint32_t width = 0;
  std::string encoding;
  uint8_t is_bigendian = 0;
  uint32_t step = 0;  // bytes per row
  const uint8_t* data = nullptr;
  size_t size = 0;
};

// An Image to be written: the same fields, owning its data.
struct RosImageData {
  uint32_t height = 0;
  uint32_t width = 0;
  std::string encoding;
  uint32_t step = 0;
  std::vector<uint8_t> data;
  uint8_t is_bigendian = 0;  // relume writes its host's order, little-endian on every target
};

// Images larger than this in either dimension are refused before anything is allocated.
inline constexpr uint32_t kMaxRosImageSide = 16384;

// rgb8, bgr8, rgba8, bgra8 or mono8 (8-bit colour as the camera coded it) -> CV_8UC3 BGR.
cv::Mat ColorFromRosImage(const RosImageView& image);
// 16UC1 / mono16 (mm) or 32FC1 (m) -> CV_16UC1 in 1/depth_scale m. *out_of_range (if given)
// counts readings beyond the 16-bit range, which become 0.
cv::Mat DepthFromRosImage(const RosImageView& image, double depth_scale,
                          size_t* out_of_range = nullptr);

// CompressedImage colour: format "jpeg", "png", or image_transport's "<enc>; jpeg compressed
// bgr8" form -> CV_8UC3 BGR (grey images are replicated).
cv::Mat ColorFromCompressed(const std::string& format, const uint8_t* data, size_t size);
// CompressedImage depth: compressed_depth_image_transport's "16UC1; compressedDepth [png]"
// (a 12-byte header, then a 16-bit PNG of millimetres) or "32FC1; compressedDepth [png]" (the
// header's two floats a, b quantise inverse depth: depth_m = a / (q - b), q = 0 none), or a
// plain 16-bit "png" of millimetres -> CV_16UC1 in 1/depth_scale m.
cv::Mat DepthFromCompressed(const std::string& format, const uint8_t* data, size_t size,
                            double depth_scale, size_t* out_of_range = nullptr);

// relume's images as Image payloads: colour as bgr8; depth_raw as 32FC1 metres (NaN where there
// is no reading; a 16-bit raw value survives the float round trip exactly); a CV_32FC1 image as
// 32FC1; CV_8UC1 as mono8.
RosImageData RosImageFromBgr8(const cv::Mat& color_bgr8);
RosImageData RosImageFromDepth(const cv::Mat& depth_raw, double depth_scale);
RosImageData RosImageFromMono32F(const cv::Mat& mono);
// depth_raw in millimetres (depth_scale 1000) as 16UC1, REP 118's other form; bit for bit.
RosImageData RosImageFromMillimetres(const cv::Mat& depth_mm);
RosImageData RosImageFromMono8(const cv::Mat& mono);

// sensor_msgs/CameraInfo's fields that relume uses.
struct RosCameraInfo {
  uint32_t height = 0;
  uint32_t width = 0;
  std::string distortion_model;  // "plumb_bob", "rational_polynomial" or "" (none)
  std::vector<double> D;
  std::array<double, 9> K{};  // row-major 3x3
};

// Intrinsics from a CameraInfo; throws RosImageError when K is not a finite pinhole matrix with
// positive focal lengths, the size is zero, or the distortion model is not OpenCV's.
core::CameraIntrinsics IntrinsicsFromCameraInfo(const RosCameraInfo& info);
RosCameraInfo CameraInfoFromIntrinsics(const core::CameraIntrinsics& intrinsics);

}  // namespace relume::io
