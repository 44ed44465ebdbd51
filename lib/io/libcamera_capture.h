#pragma once
// LibcameraCapture: streaming capture through libcamera (Debian 12 ships 0.0.3), for cameras
// that V4L2 alone does not drive well (Raspberry Pi CSI sensors and other ISP pipelines).
// Built only where the libcamera package is found. Every error names the camera.

#include <condition_variable>
#include <cstdint>
#include <deque>
#include <map>
#include <memory>
#include <mutex>
#include <stdexcept>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

namespace libcamera {
class Camera;
class CameraConfiguration;
class CameraManager;
class FrameBuffer;
class FrameBufferAllocator;
class Request;
class Stream;
}  // namespace libcamera

namespace relume::io {

class LibcameraError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct LibcameraConfig {
  std::string camera_id;  // "" = the first camera
  int width = 640;
  int height = 480;
  double fps = 30;
  double timeout_s = 2.0;
};

class LibcameraCapture {
 public:
  explicit LibcameraCapture(const LibcameraConfig& config);
  ~LibcameraCapture();
  LibcameraCapture(const LibcameraCapture&) = delete;
  LibcameraCapture& operator=(const LibcameraCapture&) = delete;

  struct Frame {
    cv::Mat image;         // CV_8UC3 BGR, owns its pixels
    int64_t stamp_ns = 0;  // sensor timestamp, CLOCK_MONOTONIC
  };
  Frame Grab();
  int width() const { return width_; }
  int height() const { return height_; }

 private:
  void OnRequestCompleted(libcamera::Request* request);
  void Cleanup();

  std::string name_;
  double timeout_s_;
  int width_ = 0, height_ = 0, stride_ = 0;
  uint32_t fourcc_ = 0;
  std::unique_ptr<libcamera::CameraManager> manager_;
  std::shared_ptr<libcamera::Camera> camera_;
  std::unique_ptr<libcamera::CameraConfiguration> config_;
  std::unique_ptr<libcamera::FrameBufferAllocator> allocator_;
  libcamera::Stream* stream_ = nullptr;
  std::vector<std::unique_ptr<libcamera::Request>> requests_;
  struct Mapping {
    void* start;
    size_t length;
    size_t offset;
    size_t bytes;
  };
  std::map<const libcamera::FrameBuffer*, Mapping> mappings_;
  bool acquired_ = false, started_ = false;

  std::mutex mutex_;
  std::condition_variable completed_cv_;
  std::deque<libcamera::Request*> completed_;
  bool disconnected_ = false;
};

}  // namespace relume::io
