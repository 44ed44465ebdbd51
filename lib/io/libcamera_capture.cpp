#include "lib/io/libcamera_capture.h"

#include <sys/mman.h>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstring>

#include <libcamera/libcamera.h>
#include <opencv2/imgproc.hpp>

#include "lib/io/pixel_formats.h"

namespace relume::io {

namespace {
// DRM fourccs as libcamera names them. RGB888 is stored B, G, R in memory: OpenCV's BGR.
constexpr uint32_t kRgb888 = 0x34324752;  // 'RG24'
constexpr uint32_t kBgr888 = 0x34324742;  // 'BG24'
}  // namespace

LibcameraCapture::LibcameraCapture(const LibcameraConfig& config)
    : name_("libcamera camera '" +
            (config.camera_id.empty() ? std::string("<first>") : config.camera_id) + "'"),
      timeout_s_(config.timeout_s) {
  using namespace libcamera;
  if (config.width <= 0 || config.height <= 0 || !(config.fps > 0) || !(config.timeout_s > 0)) {
    throw LibcameraError(name_ + ": width, height, fps and timeout_s must be > 0");
  }
  setenv("LIBCAMERA_LOG_LEVELS", "*:ERROR", 0);  // libcamera is chatty at INFO by default
  try {
    manager_ = std::make_unique<CameraManager>();
    if (manager_->start() != 0) throw LibcameraError(name_ + ": cannot start the camera manager");
    auto cameras = manager_->cameras();
    if (cameras.empty()) throw LibcameraError(name_ + ": no camera found (libcamera lists none)");
    if (config.camera_id.empty()) {
      camera_ = cameras.front();
    } else {
      camera_ = manager_->get(config.camera_id);
      if (!camera_) {
        std::string ids;
        for (const auto& c : cameras) ids += (ids.empty() ? "" : ", ") + c->id();
        throw LibcameraError(name_ + ": not found; available: " + ids);
      }
    }
    name_ = "libcamera camera '" + camera_->id() + "'";
    if (camera_->acquire() != 0) throw LibcameraError(name_ + ": busy (cannot acquire)");
    acquired_ = true;

    config_ = camera_->generateConfiguration({StreamRole::VideoRecording});
    if (!config_ || config_->empty()) throw LibcameraError(name_ + ": no video stream");
    StreamConfiguration& sc = config_->at(0);
    sc.pixelFormat = formats::RGB888;
    sc.size = Size(static_cast<unsigned>(config.width), static_cast<unsigned>(config.height));
    sc.bufferCount = 4;
    if (config_->validate() == CameraConfiguration::Invalid) {
      throw LibcameraError(name_ + ": configuration " + sc.toString() + " is invalid");
    }
    if (static_cast<int>(sc.size.width) != config.width ||
        static_cast<int>(sc.size.height) != config.height) {
      throw LibcameraError(name_ + ": size " + std::to_string(config.width) + "x" +
                           std::to_string(config.height) + " not supported; it offers " +
                           sc.size.toString());
    }
    fourcc_ = sc.pixelFormat.fourcc();
    if (fourcc_ != kRgb888 && fourcc_ != kBgr888 && fourcc_ != FourccFromString("YUYV") &&
        fourcc_ != FourccFromString("MJPG")) {
      throw LibcameraError(name_ + ": pixel format " + sc.pixelFormat.toString() +
                           " is not supported (RGB888, BGR888, YUYV or MJPEG)");
    }
    if (camera_->configure(config_.get()) != 0) throw LibcameraError(name_ + ": configure failed");
    width_ = static_cast<int>(sc.size.width);
    height_ = static_cast<int>(sc.size.height);
    stride_ = static_cast<int>(sc.stride);
    stream_ = sc.stream();

    allocator_ = std::make_unique<FrameBufferAllocator>(camera_);
    if (allocator_->allocate(stream_) < 0)
      throw LibcameraError(name_ + ": cannot allocate buffers");
    for (const auto& buffer : allocator_->buffers(stream_)) {
      const auto& planes = buffer->planes();
      if (planes.empty()) throw LibcameraError(name_ + ": buffer without planes");
      // Packed formats use one plane; map the whole dmabuf once.
      const FrameBuffer::Plane& p = planes[0];
      size_t length = p.offset + p.length;
      void* start = mmap(nullptr, length, PROT_READ, MAP_SHARED, p.fd.get(), 0);
      if (start == MAP_FAILED)
        throw LibcameraError(name_ + ": mmap failed: " + std::strerror(errno));
      mappings_[buffer.get()] = {start, length, p.offset, p.length};
      std::unique_ptr<Request> request = camera_->createRequest();
      if (!request || request->addBuffer(stream_, buffer.get()) != 0) {
        throw LibcameraError(name_ + ": cannot create a request");
      }
      requests_.push_back(std::move(request));
    }
    camera_->requestCompleted.connect(this, &LibcameraCapture::OnRequestCompleted);
    ControlList controls(controls::controls);
    const int64_t frame_us = static_cast<int64_t>(std::lround(1e6 / config.fps));
    const int64_t limits[2] = {frame_us, frame_us};
    controls.set(controls::FrameDurationLimits, Span<const int64_t, 2>(limits));
    if (camera_->start(&controls) != 0) throw LibcameraError(name_ + ": start failed");
    started_ = true;
    for (auto& r : requests_) {
      if (camera_->queueRequest(r.get()) != 0)
        throw LibcameraError(name_ + ": queueRequest failed");
    }
  } catch (...) {
    Cleanup();
    throw;
  }
}

void LibcameraCapture::Cleanup() {
  if (started_) camera_->stop();
  started_ = false;
  if (camera_) camera_->requestCompleted.disconnect(this);
  requests_.clear();
  for (auto& [buffer, m] : mappings_) munmap(m.start, m.length);
  mappings_.clear();
  allocator_.reset();
  if (acquired_) camera_->release();
  acquired_ = false;
  camera_.reset();
  if (manager_) manager_->stop();
  manager_.reset();
}

LibcameraCapture::~LibcameraCapture() {
  Cleanup();
}

void LibcameraCapture::OnRequestCompleted(libcamera::Request* request) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (request->status() == libcamera::Request::RequestCancelled) {
      disconnected_ = true;
    } else {
      completed_.push_back(request);
    }
  }
  completed_cv_.notify_all();
}

LibcameraCapture::Frame LibcameraCapture::Grab() {
  libcamera::Request* request = nullptr;
  {
    std::unique_lock<std::mutex> lock(mutex_);
    const bool ok = completed_cv_.wait_for(lock, std::chrono::duration<double>(timeout_s_),
                                           [&] { return !completed_.empty() || disconnected_; });
    if (!ok)
      throw LibcameraError(name_ + ": no frame within " + std::to_string(timeout_s_) +
                           " s (stalled)");
    if (completed_.empty()) throw LibcameraError(name_ + ": stopped streaming");
    request = completed_.front();
    completed_.pop_front();
  }
  libcamera::FrameBuffer* buffer = request->buffers().begin()->second;
  const Mapping& m = mappings_.at(buffer);
  const auto* data = static_cast<const uint8_t*>(m.start) + m.offset;
  const size_t used =
      buffer->metadata().planes().empty() ? m.bytes : buffer->metadata().planes()[0].bytesused;
  Frame out;
  out.stamp_ns = static_cast<int64_t>(buffer->metadata().timestamp);
  if (fourcc_ == kRgb888 || fourcc_ == kBgr888) {
    cv::Mat view(height_, width_, CV_8UC3, const_cast<uint8_t*>(data),
                 static_cast<size_t>(stride_));
    if (fourcc_ == kRgb888) {
      out.image = view.clone();
    } else {
      cv::cvtColor(view, out.image, cv::COLOR_RGB2BGR);
    }
  } else if (fourcc_ == FourccFromString("YUYV")) {
    out.image = DecodeYuyv(data, used, width_, height_, stride_);
  } else {
    out.image = DecodeMjpeg(data, used);
  }
  request->reuse(libcamera::Request::ReuseBuffers);
  camera_->queueRequest(request);
  return out;
}

}  // namespace relume::io
