#pragma once
// V4l2Capture: streaming capture from a V4L2 device with mmap buffers
// (VIDIOC_REQBUFS, mmap, VIDIOC_QBUF, VIDIOC_STREAMON, poll, VIDIOC_DQBUF). One RAII handle per
// open device: the destructor stops streaming, unmaps and closes. Every error names the device.

#include <cstdint>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "lib/io/v4l2_device.h"

namespace relume::io {

class V4l2Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct V4l2Config {
  std::string device = "/dev/video0";
  int width = 640;
  int height = 480;
  double fps = 30;
  // "auto" picks one the device offers: YUYV, then MJPG for colour; Z16 for depth.
  std::string pixel_format = "auto";
  bool depth = false;  // a Z16 depth stream rather than colour
  int buffers = 4;
  double timeout_s = 2.0;  // a frame must arrive within this, or Grab throws (stall)
  // Exposure and white balance, set through V4L2 controls before streaming (colour only).
  // Learning assumes that a surface's code does not change from frame to frame, so both are held
  // by default; -1 leaves a value as the device has it.
  bool auto_exposure = false;
  int exposure_100us = -1;  // V4L2_CID_EXPOSURE_ABSOLUTE, in units of 100 us
  bool auto_white_balance = false;
  int white_balance_k = -1;  // V4L2_CID_WHITE_BALANCE_TEMPERATURE
};

// What the controls came to: a device may lack any of them, which is not an error (many webcams
// have no white-balance temperature), but then the exposure is not known to be held.
struct V4l2Controls {
  bool exposure_held = false;       // manual exposure set
  bool white_balance_held = false;  // automatic white balance off
  double exposure_s = 0;            // the exposure read back at start; 0 = the device does not say
  std::vector<std::string> notes;   // each control the device refused, and why
};

class V4l2Capture {
 public:
  explicit V4l2Capture(const V4l2Config& config);
  ~V4l2Capture();
  V4l2Capture(const V4l2Capture&) = delete;
  V4l2Capture& operator=(const V4l2Capture&) = delete;

  struct Frame {
    cv::Mat image;         // CV_8UC3 BGR for colour, CV_16UC1 for depth; owns its pixels
    int64_t stamp_ns = 0;  // CLOCK_MONOTONIC
    uint32_t sequence = 0;
    double exposure_s = 0;  // V4L2_CID_EXPOSURE_ABSOLUTE at this frame; 0 = not reported
  };
  Frame Grab();

  uint32_t fourcc() const { return fourcc_; }
  const V4l2Controls& controls() const { return controls_; }
  int width() const { return width_; }
  int height() const { return height_; }

 private:
  [[noreturn]] void Fail(const std::string& what, int err) const;
  void ApplyControls(const V4l2Config& config);
  bool SetControl(uint32_t id, int32_t value, const char* name);
  double ReadExposure();  // seconds; 0 where the device does not say
  std::string device_;
  std::unique_ptr<V4l2Device> dev_;
  uint64_t frames_ = 0;
  uint32_t fourcc_ = 0;
  int width_ = 0, height_ = 0, bytes_per_line_ = 0;
  double timeout_s_;
  bool monotonic_stamps_ = false;
  bool streaming_ = false;
  V4l2Controls controls_;
  bool exposure_readable_ = false;  // the device answered VIDIOC_G_CTRL for the exposure
  struct Buffer {
    void* start = nullptr;
    size_t length = 0;
  };
  std::vector<Buffer> buffers_;
};

}  // namespace relume::io
