#include "lib/io/v4l2_capture.h"

#include <linux/videodev2.h>
#include <poll.h>
#include <sys/mman.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <ctime>

#include "lib/io/pixel_formats.h"

namespace relume::io {

namespace {

int64_t MonotonicNowNs() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1000000000LL + ts.tv_nsec;
}

}  // namespace

void V4l2Capture::Fail(const std::string& what, int err) const {
  throw V4l2Error(device_ + ": " + what + (err ? std::string(": ") + std::strerror(err) : ""));
}

bool V4l2Capture::SetControl(uint32_t id, int32_t value, const char* name) {
  v4l2_control c{};
  c.id = id;
  c.value = value;
  if (dev_->Ioctl(VIDIOC_S_CTRL, &c) == 0) return true;
  controls_.notes.push_back(device_ + ": " + name + " = " + std::to_string(value) +
                            " not set: " + std::strerror(errno));
  return false;
}

void V4l2Capture::ApplyControls(const V4l2Config& config) {
  if (config.exposure_100us < -1 || config.white_balance_k < -1) {
    Fail("exposure_100us and white_balance_k must be >= 0, or -1 to leave them", 0);
  }
  controls_.exposure_held =
      !config.auto_exposure &&
      SetControl(V4L2_CID_EXPOSURE_AUTO, V4L2_EXPOSURE_MANUAL, "V4L2_CID_EXPOSURE_AUTO");
  if (config.auto_exposure) {
    SetControl(V4L2_CID_EXPOSURE_AUTO, V4L2_EXPOSURE_APERTURE_PRIORITY, "V4L2_CID_EXPOSURE_AUTO");
  }
  if (controls_.exposure_held && config.exposure_100us >= 0) {
    controls_.exposure_held =
        SetControl(V4L2_CID_EXPOSURE_ABSOLUTE, config.exposure_100us, "V4L2_CID_EXPOSURE_ABSOLUTE");
  }
  controls_.white_balance_held =
      SetControl(V4L2_CID_AUTO_WHITE_BALANCE, config.auto_white_balance ? 1 : 0,
                 "V4L2_CID_AUTO_WHITE_BALANCE") &&
      !config.auto_white_balance;
  if (controls_.white_balance_held && config.white_balance_k >= 0) {
    SetControl(V4L2_CID_WHITE_BALANCE_TEMPERATURE, config.white_balance_k,
               "V4L2_CID_WHITE_BALANCE_TEMPERATURE");
  }
  controls_.exposure_s = ReadExposure();
  exposure_readable_ = controls_.exposure_s > 0;
}

double V4l2Capture::ReadExposure() {
  v4l2_control c{};
  c.id = V4L2_CID_EXPOSURE_ABSOLUTE;
  return dev_->Ioctl(VIDIOC_G_CTRL, &c) == 0 && c.value > 0 ? c.value * 1e-4 : 0.0;
}

V4l2Capture::V4l2Capture(const V4l2Config& config)
    : device_(config.device), timeout_s_(config.timeout_s) {
  if (config.width <= 0 || config.height <= 0) Fail("width and height must be > 0", 0);
  if (!(config.fps > 0)) Fail("fps must be > 0", 0);
  if (config.buffers < 2 || config.buffers > 32) Fail("buffers must be in [2, 32]", 0);
  dev_ = MakeV4l2Device();
  if (dev_->Open(device_) < 0) Fail("cannot open video device", errno);
  // From here on, a throw must close the device: the destructor does not run for a constructor
  // that fails, so wrap the rest.
  try {
    v4l2_capability cap{};
    if (dev_->Ioctl(VIDIOC_QUERYCAP, &cap) < 0) Fail("not a V4L2 device (VIDIOC_QUERYCAP)", errno);
    const uint32_t caps =
        (cap.capabilities & V4L2_CAP_DEVICE_CAPS) ? cap.device_caps : cap.capabilities;
    if (!(caps & V4L2_CAP_VIDEO_CAPTURE)) Fail("device does not support video capture", 0);
    if (!(caps & V4L2_CAP_STREAMING)) Fail("device does not support streaming I/O", 0);

    std::vector<uint32_t> offered;
    v4l2_fmtdesc d{};
    d.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    for (; dev_->Ioctl(VIDIOC_ENUM_FMT, &d) == 0; ++d.index) offered.push_back(d.pixelformat);
    std::string offered_text;
    for (uint32_t f : offered)
      offered_text += (offered_text.empty() ? "" : ", ") + FourccToString(f);
    const std::vector<uint32_t> supported =
        config.depth ? std::vector<uint32_t>{V4L2_PIX_FMT_Z16}
                     : std::vector<uint32_t>{V4L2_PIX_FMT_YUYV, V4L2_PIX_FMT_MJPEG};
    uint32_t want = 0;
    if (config.pixel_format == "auto") {
      for (uint32_t f : supported) {
        if (!want && std::find(offered.begin(), offered.end(), f) != offered.end()) want = f;
      }
      if (!want) {
        Fail("offers none of the supported formats (" +
                 std::string(config.depth ? "Z16" : "YUYV, MJPG") +
                 "); it offers: " + (offered_text.empty() ? "nothing" : offered_text),
             0);
      }
    } else {
      want = FourccFromString(config.pixel_format);
      if (std::find(supported.begin(), supported.end(), want) == supported.end()) {
        Fail("pixel format " + config.pixel_format + " is not supported by relume (use " +
                 (config.depth ? "Z16" : "YUYV or MJPG") + ")",
             0);
      }
    }

    v4l2_format fmt{};
    fmt.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    fmt.fmt.pix.width = static_cast<uint32_t>(config.width);
    fmt.fmt.pix.height = static_cast<uint32_t>(config.height);
    fmt.fmt.pix.pixelformat = want;
    fmt.fmt.pix.field = V4L2_FIELD_NONE;
    if (dev_->Ioctl(VIDIOC_S_FMT, &fmt) < 0) Fail("VIDIOC_S_FMT failed", errno);
    if (fmt.fmt.pix.pixelformat != want) {
      Fail("pixel format " + FourccToString(want) + " not accepted; it offers: " + offered_text, 0);
    }
    fourcc_ = fmt.fmt.pix.pixelformat;
    width_ = static_cast<int>(fmt.fmt.pix.width);
    height_ = static_cast<int>(fmt.fmt.pix.height);
    bytes_per_line_ = static_cast<int>(fmt.fmt.pix.bytesperline);
    if (width_ != config.width || height_ != config.height) {
      Fail("size " + std::to_string(config.width) + "x" + std::to_string(config.height) +
               " not supported; the driver offered " + std::to_string(width_) + "x" +
               std::to_string(height_),
           0);
    }

    v4l2_streamparm parm{};
    parm.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    parm.parm.capture.timeperframe.numerator = 1000;
    parm.parm.capture.timeperframe.denominator =
        static_cast<uint32_t>(std::lround(config.fps * 1000));
    dev_->Ioctl(VIDIOC_S_PARM, &parm);  // a driver without frame-rate control is not an error

    if (!config.depth) ApplyControls(config);

    v4l2_requestbuffers req{};
    req.count = static_cast<uint32_t>(config.buffers);
    req.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    req.memory = V4L2_MEMORY_MMAP;
    if (dev_->Ioctl(VIDIOC_REQBUFS, &req) < 0) Fail("VIDIOC_REQBUFS failed", errno);
    if (req.count < 2) Fail("too few capture buffers", 0);
    for (uint32_t i = 0; i < req.count; ++i) {
      v4l2_buffer buf{};
      buf.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
      buf.memory = V4L2_MEMORY_MMAP;
      buf.index = i;
      if (dev_->Ioctl(VIDIOC_QUERYBUF, &buf) < 0) Fail("VIDIOC_QUERYBUF failed", errno);
      void* p = dev_->Map(buf.length, static_cast<off_t>(buf.m.offset));
      if (p == MAP_FAILED) Fail("mmap of a capture buffer failed", errno);
      buffers_.push_back({p, buf.length});
      monotonic_stamps_ =
          (buf.flags & V4L2_BUF_FLAG_TIMESTAMP_MASK) == V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC;
      if (dev_->Ioctl(VIDIOC_QBUF, &buf) < 0) Fail("VIDIOC_QBUF failed", errno);
    }
    v4l2_buf_type type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    if (dev_->Ioctl(VIDIOC_STREAMON, &type) < 0) Fail("VIDIOC_STREAMON failed", errno);
    streaming_ = true;
  } catch (...) {
    for (const auto& b : buffers_) dev_->Unmap(b.start, b.length);
    dev_->Close();
    throw;
  }
}

V4l2Capture::~V4l2Capture() {
  if (streaming_) {
    v4l2_buf_type type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    dev_->Ioctl(VIDIOC_STREAMOFF, &type);
  }
  for (const auto& b : buffers_) dev_->Unmap(b.start, b.length);
  dev_->Close();
}

V4l2Capture::Frame V4l2Capture::Grab() {
  const int timeout_ms = static_cast<int>(timeout_s_ * 1000);
  short revents = 0;
  const int r = dev_->Poll(timeout_ms, &revents);
  if (r < 0) Fail("poll failed", errno);
  if (r == 0) Fail("no frame within " + std::to_string(timeout_s_) + " s (stalled)", 0);
  // A device unplugged mid-stream reports POLLERR; DQBUF then says why (ENODEV).
  if (revents & (POLLERR | POLLHUP | POLLNVAL)) {
    v4l2_buffer probe{};
    probe.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    probe.memory = V4L2_MEMORY_MMAP;
    const int err = dev_->Ioctl(VIDIOC_DQBUF, &probe) < 0 ? errno : 0;
    Fail("device stopped streaming (disconnected?) after " + std::to_string(frames_) + " frames",
         err);
  }

  v4l2_buffer buf{};
  buf.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  buf.memory = V4L2_MEMORY_MMAP;
  if (dev_->Ioctl(VIDIOC_DQBUF, &buf) < 0) {
    Fail("device stopped streaming (VIDIOC_DQBUF) after " + std::to_string(frames_) + " frames",
         errno);
  }
  if (buf.index >= buffers_.size() || buf.bytesused > buffers_[buf.index].length)
    Fail("driver returned an invalid buffer", 0);
  Frame out;
  out.sequence = buf.sequence;
  // Held, the exposure is what was read back; automatic, it moves, and each frame is stamped with
  // the value the driver reports as it is dequeued.
  out.exposure_s =
      controls_.exposure_held || !exposure_readable_ ? controls_.exposure_s : ReadExposure();
  out.stamp_ns = monotonic_stamps_ ? static_cast<int64_t>(buf.timestamp.tv_sec) * 1000000000LL +
                                         static_cast<int64_t>(buf.timestamp.tv_usec) * 1000
                                   : MonotonicNowNs();
  const auto* data = static_cast<const uint8_t*>(buffers_.at(buf.index).start);
  try {
    if (fourcc_ == V4L2_PIX_FMT_YUYV) {
      out.image = DecodeYuyv(data, buf.bytesused, width_, height_, bytes_per_line_);
    } else if (fourcc_ == V4L2_PIX_FMT_MJPEG) {
      out.image = DecodeMjpeg(data, buf.bytesused);
    } else {
      out.image = DecodeZ16(data, buf.bytesused, width_, height_, bytes_per_line_);
    }
  } catch (const std::exception& e) {
    dev_->Ioctl(VIDIOC_QBUF, &buf);
    throw V4l2Error(device_ + ": " + e.what());
  }
  // The decoded image owns its pixels, so the buffer can go straight back to the driver.
  if (dev_->Ioctl(VIDIOC_QBUF, &buf) < 0) Fail("VIDIOC_QBUF failed", errno);
  ++frames_;
  return out;
}

}  // namespace relume::io
