// V4L2 without a camera: the pixel conversions against closed forms, and every error path that
// needs no hardware.
#include <cmath>
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "lib/graph/executor.h"
#include "lib/graph/graph.h"
#include "lib/graph/launch_file.h"
#include "lib/io/pixel_formats.h"
#ifdef RELUME_WITH_V4L2
#include "lib/io/v4l2_capture.h"
#endif

namespace relume::io {
namespace {

// BT.601 limited-range YCbCr to RGB, the closed form the YUYV conversion must follow.
cv::Vec3b Bt601(int y, int u, int v) {
  const double c = y - 16, d = u - 128, e = v - 128;
  auto clamp = [](double x) {
    return static_cast<uint8_t>(std::lround(std::clamp(x, 0.0, 255.0)));
  };
  return {clamp(1.164 * c + 2.018 * d), clamp(1.164 * c - 0.391 * d - 0.813 * e),
          clamp(1.164 * c + 1.596 * e)};
}

TEST(PixelFormats, YuyvMatchesBt601WithRowPadding) {
  const int w = 6, h = 3, bpl = 2 * w + 4;  // 4 padding bytes per row, as some drivers add
  std::vector<uint8_t> buf(bpl * h, 0xEE);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; x += 2) {
      uint8_t* p = &buf[y * bpl + 2 * x];
      p[0] = static_cast<uint8_t>(16 + 40 * y + 10 * x);  // Y0
      p[1] = static_cast<uint8_t>(90 + 20 * x);           // U
      p[2] = static_cast<uint8_t>(30 + 40 * y + 10 * x);  // Y1
      p[3] = static_cast<uint8_t>(200 - 15 * x);          // V
    }
  }
  cv::Mat bgr = DecodeYuyv(buf.data(), buf.size(), w, h, bpl);
  ASSERT_EQ(bgr.type(), CV_8UC3);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      const uint8_t* p = &buf[y * bpl + 2 * (x & ~1)];
      cv::Vec3b want = Bt601(x % 2 ? p[2] : p[0], p[1], p[3]);
      cv::Vec3b got = bgr.at<cv::Vec3b>(y, x);
      for (int k = 0; k < 3; ++k) EXPECT_NEAR(got[k], want[k], 2) << "pixel " << x << "," << y;
    }
  }
}

TEST(PixelFormats, MjpegDecodesAndRejectsGarbage) {
  cv::Mat img(48, 64, CV_8UC3);
  cv::randu(img, 0, 255);
  cv::GaussianBlur(img, img, cv::Size(9, 9), 3);  // smooth, so JPEG keeps it close
  std::vector<uint8_t> jpg;
  cv::imencode(".jpg", img, jpg, {cv::IMWRITE_JPEG_QUALITY, 95});
  cv::Mat back = DecodeMjpeg(jpg.data(), jpg.size());
  ASSERT_EQ(back.size(), img.size());
  EXPECT_GT(cv::PSNR(back, img), 35.0);
  std::vector<uint8_t> junk(100, 0x42);
  EXPECT_THROW(DecodeMjpeg(junk.data(), junk.size()), std::runtime_error);
  junk[0] = 0xFF;
  junk[1] = 0xD8;  // a JPEG start marker, then nonsense
  EXPECT_THROW(DecodeMjpeg(junk.data(), junk.size()), std::runtime_error);
}

TEST(PixelFormats, Z16CopiesRowsExactly) {
  const int w = 5, h = 2, bpl = 12;
  std::vector<uint8_t> buf(bpl * h, 0);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      const uint16_t v = static_cast<uint16_t>(1000 * y + 7 * x + 300);
      buf[y * bpl + 2 * x] = v & 0xff;
      buf[y * bpl + 2 * x + 1] = v >> 8;
    }
  }
  cv::Mat d = DecodeZ16(buf.data(), buf.size(), w, h, bpl);
  ASSERT_EQ(d.type(), CV_16UC1);
  EXPECT_EQ(d.at<uint16_t>(1, 4), 1000 + 28 + 300);
  EXPECT_EQ(d.at<uint16_t>(0, 0), 300);
}

TEST(PixelFormats, TruncatedFramesAndBadSizesAreErrors) {
  std::vector<uint8_t> buf(10);
  EXPECT_THROW(DecodeYuyv(buf.data(), buf.size(), 4, 4, 8), std::runtime_error);
  EXPECT_THROW(DecodeYuyv(buf.data(), buf.size(), 3, 1, 6), std::runtime_error);
  EXPECT_THROW(DecodeZ16(buf.data(), buf.size(), 4, 4, 8), std::runtime_error);
  EXPECT_THROW(DecodeZ16(buf.data(), buf.size(), 4, 1, 6), std::runtime_error);
  EXPECT_EQ(FourccToString(FourccFromString("YUYV")), "YUYV");
  EXPECT_THROW(FourccFromString("YUV"), std::runtime_error);
}

#ifdef RELUME_WITH_V4L2
TEST(V4l2Capture, MissingDeviceIsNamed) {
  V4l2Config c;
  c.device = "/dev/video99";
  try {
    V4l2Capture cap(c);
    FAIL();
  } catch (const V4l2Error& e) {
    EXPECT_NE(std::string(e.what()).find("/dev/video99"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("No such file"), std::string::npos) << e.what();
  }
}

TEST(V4l2Capture, NonVideoDevicesAreRejectedByName) {
  for (std::string path :
       {std::string("/dev/null"),
        (std::filesystem::temp_directory_path() / "relume_not_a_camera").string()}) {
    std::ofstream(path, std::ios::app).flush();
    V4l2Config c;
    c.device = path;
    try {
      V4l2Capture cap(c);
      FAIL() << path;
    } catch (const V4l2Error& e) {
      EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("not a V4L2 device"), std::string::npos) << e.what();
    }
  }
}

TEST(V4l2Capture, BadConfigurationIsRejectedBeforeOpening) {
  V4l2Config c;
  c.device = "/dev/null";
  c.fps = 0;
  EXPECT_THROW(V4l2Capture cap(c), V4l2Error);
}

TEST(V4l2Camera, RecordLaunchFailsNamingTheDevice) {
  auto launch = graph::LoadLaunchFile(
      std::string(RELUME_SOURCE_DIR) + "/launch/v4l2_record.yaml",
      {{"device", "/dev/video99"},
       {"out", (std::filesystem::temp_directory_path() / "relume_v").string()}});
  graph::RunResult r = graph::RunGraph(graph::BuildGraph(launch));
  EXPECT_FALSE(r.ok);
  EXPECT_EQ(r.failed_node, "camera");
  EXPECT_NE(r.error.find("/dev/video99"), std::string::npos) << r.error;
}

TEST(V4l2Camera, BadParametersNameTheKey) {
  try {
    graph::BuildGraph(graph::LoadLaunchString(
        "nodes:\n  - type: v4l2_camera\n    params: {pixel_format: RGB3}\n", "cam.yaml"));
    FAIL();
  } catch (const graph::LaunchError& e) {
    EXPECT_NE(std::string(e.what()).find("cam.yaml:3"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("parameter 'pixel_format'"), std::string::npos);
  }
}
#endif

}  // namespace
}  // namespace relume::io

#ifdef RELUME_WITH_LIBCAMERA
namespace relume::io {
namespace {
TEST(LibcameraCamera, UnknownCameraFailsNamingIt) {
  auto graph = graph::BuildGraph(graph::LoadLaunchString(
      "nodes:\n  - {type: libcamera_camera, name: cam, params: {camera_id: no_such_camera_42}}\n",
      "lc.yaml"));
  graph::RunResult r = graph::RunGraph(graph);
  EXPECT_FALSE(r.ok);
  EXPECT_EQ(r.failed_node, "cam");
  EXPECT_NE(r.error.find("no_such_camera_42"), std::string::npos) << r.error;
}
}  // namespace
}  // namespace relume::io
#endif
