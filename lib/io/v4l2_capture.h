#pragma once
// V4l2Capture: streaming capture from a V4L2 device with mmap buffers
// (VIDIOC_REQBUFS, mmap, VIDIOC_QBUF, VIDIOC_STREAMON, poll, VIDIOC_DQBUF). One RAII handle per
// open device: the destructor stops streaming, unmaps and closes. Every error names the device.

#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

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
  };
  Frame Grab();

  uint32_t fourcc() const { return fourcc_; }
  int width() const { return width_; }
  int height() const { return height_; }

 private:
  [[noreturn]] void Fail(const std::string& what, int err) const;
  std::string device_;
  int fd_ = -1;
  uint32_t fourcc_ = 0;
  int width_ = 0, height_ = 0, bytes_per_line_ = 0;
  double timeout_s_;
  bool monotonic_stamps_ = false;
  bool streaming_ = false;
  struct Buffer {
    void* start = nullptr;
    size_t length = 0;
  };
  std::vector<Buffer> buffers_;
};

}  // namespace relume::io
