// ROS message payloads to relume's frames and back (lib/io/ros_image.h), against values worked
// out by hand and against exhaustive round trips.
#include "lib/io/ros_image.h"

#include <cmath>
#include <cstring>
#include <limits>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

namespace relume::io {
namespace {

RosImageView View(const std::vector<uint8_t>& data, uint32_t w, uint32_t h, uint32_t step,
                  const std::string& encoding, uint8_t big = 0) {
  return {h, w, encoding, big, step, data.data(), data.size()};
}

TEST(RosImage, Rgb8WithPaddedRowsBecomesBgr) {
  const uint32_t w = 3, h = 2, step = 3 * w + 3;
  std::vector<uint8_t> d(step * h, 0xee);
  for (uint32_t r = 0; r < h; ++r)
    for (uint32_t c = 0; c < w; ++c)
      for (int ch = 0; ch < 3; ++ch) d[r * step + 3 * c + ch] = 10 * r + 3 * c + ch;
  const cv::Mat m = ColorFromRosImage(View(d, w, h, step, "rgb8"));
  ASSERT_EQ(m.type(), CV_8UC3);
  for (uint32_t r = 0; r < h; ++r)
    for (uint32_t c = 0; c < w; ++c) {
      const cv::Vec3b p = m.at<cv::Vec3b>(r, c);
      EXPECT_EQ(p[0], 10 * r + 3 * c + 2);  // blue was the third byte
      EXPECT_EQ(p[2], 10 * r + 3 * c + 0);
    }
}

TEST(RosImage, Mono8IsReplicatedAndBgrCopied) {
  const std::vector<uint8_t> g = {1, 2, 3, 4};
  const cv::Mat m = ColorFromRosImage(View(g, 2, 2, 2, "mono8"));
  EXPECT_EQ(m.at<cv::Vec3b>(1, 0), cv::Vec3b(3, 3, 3));
  const std::vector<uint8_t> b = {1, 2, 3, 4, 5, 6};
  EXPECT_EQ(ColorFromRosImage(View(b, 2, 1, 6, "bgr8")).at<cv::Vec3b>(0, 1), cv::Vec3b(4, 5, 6));
}

TEST(RosImage, BadPayloadsNameWhatIsWrong) {
  const std::vector<uint8_t> d(18);
  auto message = [&](const RosImageView& v) {
    try {
      ColorFromRosImage(v);
    } catch (const RosImageError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(message(View(d, 3, 2, 9, "yuv422")).find("'yuv422' is not supported"),
            std::string::npos);
  EXPECT_NE(message(View(d, 3, 2, 8, "rgb8")).find("step 8 is shorter"), std::string::npos);
  EXPECT_NE(message(View(d, 3, 3, 9, "rgb8")).find("needs 27"), std::string::npos);
  EXPECT_NE(message(View(d, 0, 2, 9, "rgb8")).find("empty image"), std::string::npos);
  EXPECT_NE(message(View(d, 20000, 1, 60000, "rgb8")).find("larger than"), std::string::npos);
  // The last row needs its pixels only, not a whole step.
  EXPECT_EQ(message(View(std::vector<uint8_t>(10 + 9), 3, 2, 10, "rgb8")), "no error");
}

TEST(RosImage, DepthInMetresAndMillimetresByRep118) {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float m[4] = {1.0f, nan, 20.0f, -1.0f};
  std::vector<uint8_t> d(16);
  std::memcpy(d.data(), m, 16);
  size_t dropped = 0;
  const cv::Mat raw = DepthFromRosImage(View(d, 4, 1, 16, "32FC1"), 5000, &dropped);
  EXPECT_EQ(raw.at<uint16_t>(0, 0), 5000);
  EXPECT_EQ(raw.at<uint16_t>(0, 1), 0);  // NaN: no reading
  EXPECT_EQ(raw.at<uint16_t>(0, 2), 0);  // 100000 raw does not fit 16 bits: dropped, counted
  EXPECT_EQ(raw.at<uint16_t>(0, 3), 0);
  EXPECT_EQ(dropped, 1u);
  // 16UC1 big-endian millimetres, to relume's 1/5000 m.
  const std::vector<uint8_t> be = {0x03, 0xe8, 0x00, 0x00};  // 1000 mm, 0
  const cv::Mat r2 = DepthFromRosImage(View(be, 2, 1, 4, "16UC1", 1), 5000);
  EXPECT_EQ(r2.at<uint16_t>(0, 0), 5000);
  EXPECT_EQ(r2.at<uint16_t>(0, 1), 0);
  EXPECT_THROW(DepthFromRosImage(View(be, 2, 1, 4, "8UC1"), 5000), RosImageError);
  EXPECT_THROW(DepthFromRosImage(View(be, 2, 1, 4, "16UC1"), 0), RosImageError);
}

TEST(RosImage, EveryRawDepthSurvivesTheFloatMetresRoundTrip) {
  for (double scale : {1000.0, 5000.0, 4096.0}) {
    cv::Mat raw(256, 256, CV_16UC1);
    for (int v = 0; v < 65536; ++v) raw.at<uint16_t>(v / 256, v % 256) = static_cast<uint16_t>(v);
    const RosImageData ros = RosImageFromDepth(raw, scale);
    ASSERT_EQ(ros.encoding, "32FC1");
    EXPECT_TRUE(std::isnan(reinterpret_cast<const float*>(ros.data.data())[0]));
    const cv::Mat back = DepthFromRosImage(
        {ros.height, ros.width, ros.encoding, 0, ros.step, ros.data.data(), ros.data.size()},
        scale);
    EXPECT_EQ(cv::countNonZero(back != raw), 0) << "depth_scale " << scale;
  }
}

TEST(RosImage, CompressedDepthOfTheImageTransport) {
  cv::Mat mm(2, 3, CV_16UC1);
  for (int i = 0; i < 6; ++i) mm.at<uint16_t>(i / 3, i % 3) = static_cast<uint16_t>(i * 700);
  std::vector<uint8_t> png;
  cv::imencode(".png", mm, png);
  std::vector<uint8_t> msg(12, 0);
  msg.insert(msg.end(), png.begin(), png.end());
  const cv::Mat raw = DepthFromCompressed("16UC1; compressedDepth", msg.data(), msg.size(), 1000);
  EXPECT_EQ(cv::countNonZero(raw != mm), 0);
  // 32FC1: inverse depth, depth_m = a / (q - b).
  const float a = 2.0f, b = -1.0f;
  std::memcpy(msg.data() + 4, &a, 4);
  std::memcpy(msg.data() + 8, &b, 4);
  const cv::Mat inv =
      DepthFromCompressed("32FC1; compressedDepth png", msg.data(), msg.size(), 5000);
  EXPECT_EQ(inv.at<uint16_t>(0, 0), 0);  // q = 0: no reading
  EXPECT_EQ(inv.at<uint16_t>(0, 1), std::lround(2.0 / 701 * 5000));
  EXPECT_THROW(DepthFromCompressed("16UC1; compressedDepth", msg.data(), 8, 1000), RosImageError);
  EXPECT_THROW(DepthFromCompressed("jpeg", png.data(), png.size(), 1000), RosImageError);
  // Colour PNG bytes in a depth message decode, but to the wrong type: refused.
  std::vector<uint8_t> rgb;
  cv::imencode(".png", cv::Mat(2, 2, CV_8UC3, cv::Scalar(1, 2, 3)), rgb);
  EXPECT_THROW(DepthFromCompressed("png", rgb.data(), rgb.size(), 1000), RosImageError);
  const cv::Mat c = ColorFromCompressed("rgb8; png compressed bgr8", rgb.data(), rgb.size());
  EXPECT_EQ(c.at<cv::Vec3b>(1, 1), cv::Vec3b(1, 2, 3));
  EXPECT_THROW(ColorFromCompressed("jpeg", rgb.data(), rgb.size()), RosImageError);  // not JPEG
  EXPECT_THROW(ColorFromCompressed("tiff", rgb.data(), rgb.size()), RosImageError);
}

TEST(RosImage, CameraInfoToIntrinsicsAndBack) {
  RosCameraInfo info;
  info.width = 640;
  info.height = 480;
  info.K = {525, 0, 319.5, 0, 526, 239.5, 0, 0, 1};
  info.distortion_model = "plumb_bob";
  info.D = {0.1, -0.2, 0.001, 0.002, 0.3};
  const core::CameraIntrinsics k = IntrinsicsFromCameraInfo(info);
  EXPECT_EQ(k.fx, 525);
  EXPECT_EQ(k.fy, 526);
  EXPECT_EQ(k.cx, 319.5);
  EXPECT_EQ(k.cy, 239.5);
  EXPECT_EQ(k.distortion, info.D);
  const RosCameraInfo back = CameraInfoFromIntrinsics(k);
  EXPECT_EQ(back.K, info.K);
  EXPECT_EQ(back.D, info.D);
  RosCameraInfo zeros = info;  // an uncalibrated driver publishes K = 0
  zeros.K = {};
  EXPECT_THROW(IntrinsicsFromCameraInfo(zeros), RosImageError);
  RosCameraInfo fisheye = info;
  fisheye.distortion_model = "equidistant";
  EXPECT_THROW(IntrinsicsFromCameraInfo(fisheye), RosImageError);
  fisheye.D.assign(5, 0.0);  // no distortion: the model does not matter
  EXPECT_NO_THROW(IntrinsicsFromCameraInfo(fisheye));
}

}  // namespace
}  // namespace relume::io
