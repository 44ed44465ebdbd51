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
#include <linux/videodev2.h>
#include <poll.h>
#include <sys/mman.h>

#include <cerrno>

#include <map>
#include <memory>
#include <utility>
#include <vector>

#include "lib/io/calibration_io.h"
#include "lib/io/rgbd_dataset.h"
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

// A camera's controls, shared with the test that reads them after the capture set them. The
// manual exposure and the white-balance temperature are refused (EBUSY) while their automatic
// control is on, as a driver may refuse them; while automatic exposure is on, the exposure moves
// with each frame dequeued, to kAutoExposureBase + kAutoExposureStep * sequence (100 us units).
struct ControlTable {
  static constexpr int32_t kAutoExposureBase = 100, kAutoExposureStep = 10;
  std::map<uint32_t, int32_t> values;              // the controls the camera has
  std::vector<std::pair<uint32_t, int32_t>> sets;  // each VIDIOC_S_CTRL accepted, in order

  int Set(const v4l2_control& c) {
    if (!values.count(c.id)) return Err(EINVAL);
    if ((c.id == V4L2_CID_EXPOSURE_ABSOLUTE && Automatic(V4L2_CID_EXPOSURE_AUTO)) ||
        (c.id == V4L2_CID_WHITE_BALANCE_TEMPERATURE && Automatic(V4L2_CID_AUTO_WHITE_BALANCE))) {
      return Err(EBUSY);
    }
    values[c.id] = c.value;
    sets.emplace_back(c.id, c.value);
    return 0;
  }
  int Get(v4l2_control* c) const {
    const auto it = values.find(c->id);
    if (it == values.end()) return Err(EINVAL);
    c->value = it->second;
    return 0;
  }
  void FrameDequeued(uint32_t sequence) {
    if (Automatic(V4L2_CID_EXPOSURE_AUTO) && values.count(V4L2_CID_EXPOSURE_ABSOLUTE)) {
      values[V4L2_CID_EXPOSURE_ABSOLUTE] =
          kAutoExposureBase + kAutoExposureStep * static_cast<int32_t>(sequence);
    }
  }
  bool Automatic(uint32_t id) const {
    const auto it = values.find(id);
    if (it == values.end()) return false;
    return id == V4L2_CID_EXPOSURE_AUTO ? it->second != V4L2_EXPOSURE_MANUAL : it->second != 0;
  }
  size_t SetIndex(uint32_t id) const {  // position of id's first accepted set; sets.size() if none
    size_t k = 0;
    while (k < sets.size() && sets[k].first != id) ++k;
    return k;
  }
  static int Err(int e) {
    errno = e;
    return -1;
  }
};

// A webcam's four controls as uvcvideo lists them, automatic as it powers up.
std::shared_ptr<ControlTable> WebcamControls() {
  auto t = std::make_shared<ControlTable>();
  t->values = {{V4L2_CID_EXPOSURE_AUTO, V4L2_EXPOSURE_APERTURE_PRIORITY},
               {V4L2_CID_EXPOSURE_ABSOLUTE, 156},
               {V4L2_CID_AUTO_WHITE_BALANCE, 1},
               {V4L2_CID_WHITE_BALANCE_TEMPERATURE, 4600}};
  return t;
}

// A YUYV camera that streams `frames` frames and is then unplugged: poll reports POLLERR and
// VIDIOC_DQBUF fails with ENODEV, as the kernel's uvcvideo driver does. Without a control
// table it has no controls.
class UnpluggedCamera final : public V4l2Device {
 public:
  explicit UnpluggedCamera(int frames, std::shared_ptr<ControlTable> controls = nullptr)
      : frames_left_(frames), controls_(std::move(controls)) {}
  int Open(const std::string&) override { return 0; }
  int Ioctl(unsigned long request, void* arg) override {
    switch (request) {
      case VIDIOC_QUERYCAP: {
        auto* cap = static_cast<v4l2_capability*>(arg);
        cap->capabilities = V4L2_CAP_VIDEO_CAPTURE | V4L2_CAP_STREAMING;
        return 0;
      }
      case VIDIOC_ENUM_FMT: {
        auto* d = static_cast<v4l2_fmtdesc*>(arg);
        if (d->index > 0) return Err(EINVAL);
        d->pixelformat = V4L2_PIX_FMT_YUYV;
        return 0;
      }
      case VIDIOC_S_FMT: {
        auto* f = static_cast<v4l2_format*>(arg);
        width_ = static_cast<int>(f->fmt.pix.width);
        height_ = static_cast<int>(f->fmt.pix.height);
        f->fmt.pix.bytesperline = static_cast<uint32_t>(2 * width_);
        return 0;
      }
      case VIDIOC_S_PARM:
        return 0;
      case VIDIOC_S_CTRL:
        return controls_ ? controls_->Set(*static_cast<v4l2_control*>(arg)) : Err(EINVAL);
      case VIDIOC_G_CTRL:
        return controls_ ? controls_->Get(static_cast<v4l2_control*>(arg)) : Err(EINVAL);
      case VIDIOC_REQBUFS: {
        auto* r = static_cast<v4l2_requestbuffers*>(arg);
        buffers_.assign(r->count, std::vector<uint8_t>(2 * width_ * height_, 128));
        return 0;
      }
      case VIDIOC_QUERYBUF: {
        auto* b = static_cast<v4l2_buffer*>(arg);
        b->length = static_cast<uint32_t>(buffers_.at(b->index).size());
        b->m.offset = b->index;
        return 0;
      }
      case VIDIOC_QBUF:
        queued_.push_back(static_cast<v4l2_buffer*>(arg)->index);
        return 0;
      case VIDIOC_DQBUF: {
        if (gone() || queued_.empty()) return Err(ENODEV);
        auto* b = static_cast<v4l2_buffer*>(arg);
        b->index = queued_.front();
        queued_.erase(queued_.begin());
        b->bytesused = static_cast<uint32_t>(buffers_[b->index].size());
        b->sequence = sequence_++;
        if (controls_) controls_->FrameDequeued(b->sequence);
        --frames_left_;
        return 0;
      }
      case VIDIOC_STREAMON:
      case VIDIOC_STREAMOFF:
        return gone() && request == VIDIOC_STREAMON ? Err(ENODEV) : 0;
    }
    return Err(ENOTTY);
  }
  int Poll(int, short* revents) override {
    *revents = gone() ? POLLERR : POLLIN;
    return 1;
  }
  void* Map(size_t, off_t offset) override { return buffers_.at(offset).data(); }
  void Unmap(void*, size_t) override {}
  void Close() override {}

 private:
  bool gone() const { return frames_left_ <= 0; }
  static int Err(int e) {
    errno = e;
    return -1;
  }
  int frames_left_;
  std::shared_ptr<ControlTable> controls_;
  int width_ = 0, height_ = 0;
  uint32_t sequence_ = 0;
  std::vector<std::vector<uint8_t>> buffers_;
  std::vector<uint32_t> queued_;
};

struct FakeCameras {
  explicit FakeCameras(int frames, std::shared_ptr<ControlTable> controls = nullptr) {
    previous = SetV4l2DeviceFactoryForTesting(
        [frames, controls] { return std::make_unique<UnpluggedCamera>(frames, controls); });
  }
  ~FakeCameras() { SetV4l2DeviceFactoryForTesting(previous); }
  V4l2DeviceFactory previous;
};

TEST(V4l2Capture, ADeviceUnpluggedMidStreamIsNamedWithItsReason) {
  FakeCameras fake(3);
  V4l2Config c;
  c.device = "/dev/video_unplugged";
  V4l2Capture cap(c);
  for (uint32_t i = 0; i < 3; ++i) EXPECT_EQ(cap.Grab().sequence, i);
  try {
    cap.Grab();
    FAIL() << "a frame from a device that is gone";
  } catch (const V4l2Error& e) {
    EXPECT_NE(std::string(e.what()).find("/dev/video_unplugged"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("No such device"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("after 3 frames"), std::string::npos) << e.what();
  }
}

// Through the shipped launch file: the camera node fails naming itself and the device, and the
// recorder keeps every frame it was given, listed consistently.
TEST(V4l2Camera, AnUnpluggedCameraEndsTheGraphAndTheRecordingStaysWhole) {
  FakeCameras fake(5);
  const std::filesystem::path out =
      std::filesystem::temp_directory_path() / "relume_v4l2_unplugged";
  std::filesystem::remove_all(out);
  auto launch = graph::LoadLaunchFile(std::string(RELUME_SOURCE_DIR) + "/launch/v4l2_record.yaml",
                                      {{"device", "/dev/video_unplugged"}, {"out", out.string()}});
  graph::RunResult r = graph::RunGraph(graph::BuildGraph(launch));
  EXPECT_FALSE(r.ok);
  EXPECT_EQ(r.failed_node, "camera");
  EXPECT_NE(r.error.find("/dev/video_unplugged"), std::string::npos) << r.error;
  EXPECT_NE(r.error.find("No such device"), std::string::npos) << r.error;
  RgbdDataset d = OpenRgbdDataset(out.string());
  EXPECT_EQ(d.frames.size(), 5u);
  for (const auto& f : d.frames) EXPECT_FALSE(cv::imread(f.color_path).empty()) << f.color_path;
}

TEST(V4l2Capture, HoldsExposureAndWhiteBalanceByDefaultAndStampsTheExposureReadBack) {
  const auto t = WebcamControls();
  FakeCameras fake(10, t);
  V4l2Capture cap(V4l2Config{});
  EXPECT_EQ(t->values[V4L2_CID_EXPOSURE_AUTO], V4L2_EXPOSURE_MANUAL);
  EXPECT_EQ(t->values[V4L2_CID_AUTO_WHITE_BALANCE], 0);
  EXPECT_EQ(t->values[V4L2_CID_EXPOSURE_ABSOLUTE], 156) << "-1 leaves it as the device has it";
  EXPECT_EQ(t->values[V4L2_CID_WHITE_BALANCE_TEMPERATURE], 4600);
  EXPECT_TRUE(cap.controls().exposure_held);
  EXPECT_TRUE(cap.controls().white_balance_held);
  EXPECT_TRUE(cap.controls().notes.empty());
  EXPECT_DOUBLE_EQ(cap.controls().exposure_s, 0.0156);
  for (int i = 0; i < 3; ++i) EXPECT_DOUBLE_EQ(cap.Grab().exposure_s, 0.0156) << i;
}

TEST(V4l2Capture, SetsTheExposureAndTemperatureAskedForAfterTheirAutomaticControls) {
  const auto t = WebcamControls();
  FakeCameras fake(10, t);
  V4l2Config c;
  c.exposure_100us = 250;
  c.white_balance_k = 5000;
  V4l2Capture cap(c);
  EXPECT_EQ(t->values[V4L2_CID_EXPOSURE_ABSOLUTE], 250);
  EXPECT_EQ(t->values[V4L2_CID_WHITE_BALANCE_TEMPERATURE], 5000);
  EXPECT_LT(t->SetIndex(V4L2_CID_EXPOSURE_AUTO), t->SetIndex(V4L2_CID_EXPOSURE_ABSOLUTE));
  EXPECT_LT(t->SetIndex(V4L2_CID_AUTO_WHITE_BALANCE),
            t->SetIndex(V4L2_CID_WHITE_BALANCE_TEMPERATURE));
  EXPECT_TRUE(cap.controls().exposure_held);
  EXPECT_TRUE(cap.controls().white_balance_held);
  EXPECT_TRUE(cap.controls().notes.empty());
  EXPECT_DOUBLE_EQ(cap.Grab().exposure_s, 0.025);
}

TEST(V4l2Capture, AutomaticExposureIsNotHeldAndEachFrameHasItsOwn) {
  const auto t = WebcamControls();
  FakeCameras fake(10, t);
  V4l2Config c;
  c.auto_exposure = true;
  c.auto_white_balance = true;
  V4l2Capture cap(c);
  EXPECT_EQ(t->values[V4L2_CID_EXPOSURE_AUTO], V4L2_EXPOSURE_APERTURE_PRIORITY);
  EXPECT_EQ(t->values[V4L2_CID_AUTO_WHITE_BALANCE], 1);
  EXPECT_FALSE(cap.controls().exposure_held);
  EXPECT_FALSE(cap.controls().white_balance_held);
  for (int i = 0; i < 3; ++i) {
    const V4l2Capture::Frame f = cap.Grab();
    EXPECT_DOUBLE_EQ(f.exposure_s, 1e-4 * (ControlTable::kAutoExposureBase +
                                           ControlTable::kAutoExposureStep * f.sequence))
        << f.sequence;
  }
}

TEST(V4l2Capture, ACameraWithoutControlsStreamsAndSaysWhatItLacks) {
  FakeCameras fake(10);
  V4l2Capture cap(V4l2Config{});
  EXPECT_FALSE(cap.controls().exposure_held);
  EXPECT_FALSE(cap.controls().white_balance_held);
  EXPECT_EQ(cap.controls().exposure_s, 0.0);
  std::string notes;
  for (const std::string& n : cap.controls().notes) notes += n + "\n";
  EXPECT_NE(notes.find("V4L2_CID_EXPOSURE_AUTO"), std::string::npos) << notes;
  EXPECT_NE(notes.find("V4L2_CID_AUTO_WHITE_BALANCE"), std::string::npos) << notes;
  EXPECT_NE(notes.find("Invalid argument"), std::string::npos) << notes;
  EXPECT_EQ(cap.Grab().exposure_s, 0.0);
}

// Through the shipped launch file: a camera that holds exposure and white balance is recorded
// with exposure_fixed (so the learner fits no gain to it); one without the controls, or without
// those of white balance, is not.
TEST(V4l2Camera, ARecordingIsMarkedExposureFixedOnlyWhenTheCameraHoldsBoth) {
  auto exposure_only = WebcamControls();
  exposure_only->values.erase(V4L2_CID_AUTO_WHITE_BALANCE);
  exposure_only->values.erase(V4L2_CID_WHITE_BALANCE_TEMPERATURE);
  for (const auto& table : {WebcamControls(), exposure_only, std::shared_ptr<ControlTable>()}) {
    const bool has_controls = table && table->values.size() == 4;
    FakeCameras fake(10, table);
    const std::filesystem::path out =
        std::filesystem::temp_directory_path() / "relume_v4l2_controls";
    std::filesystem::remove_all(out);
    auto launch = graph::LoadLaunchFile(
        std::string(RELUME_SOURCE_DIR) + "/launch/v4l2_record.yaml",
        {{"device", "/dev/video_fake"}, {"out", out.string()}, {"frames", "3"}});
    graph::RunResult r = graph::RunGraph(graph::BuildGraph(launch));
    ASSERT_TRUE(r.ok) << r.error;
    const RgbdDataset d = OpenRgbdDataset(out.string());
    EXPECT_EQ(d.frames.size(), 3u);
    EXPECT_EQ(LoadCalibration(d.calibration_path).exposure_fixed, has_controls);
  }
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
