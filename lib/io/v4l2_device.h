#pragma once
// The system calls V4l2Capture makes on a video device, behind an interface, so that a test can
// play a device that misbehaves (disappears mid-stream with ENODEV, stalls) without hardware.
// Each call follows its system call's contract: -1 (or MAP_FAILED) with errno set on failure.

#include <sys/types.h>

#include <cstddef>
#include <functional>
#include <memory>
#include <string>

namespace relume::io {

class V4l2Device {
 public:
  virtual ~V4l2Device() = default;
  virtual int Open(const std::string& path) = 0;  // 0, or -1 and errno
  virtual int Ioctl(unsigned long request, void* arg) = 0;
  // poll(2) for input on the device: > 0 ready (revents set), 0 timed out, -1 and errno.
  virtual int Poll(int timeout_ms, short* revents) = 0;
  virtual void* Map(size_t length, off_t offset) = 0;  // MAP_FAILED and errno on failure
  virtual void Unmap(void* start, size_t length) = 0;
  virtual void Close() = 0;
};

// The kernel's: open(2), ioctl(2) (retried on EINTR), poll(2), mmap(2), munmap(2), close(2).
std::unique_ptr<V4l2Device> MakeKernelV4l2Device();

// What V4l2Capture opens its devices with; the kernel's unless a test replaced it. Returns the
// factory it replaced.
using V4l2DeviceFactory = std::function<std::unique_ptr<V4l2Device>()>;
V4l2DeviceFactory SetV4l2DeviceFactoryForTesting(V4l2DeviceFactory factory);
std::unique_ptr<V4l2Device> MakeV4l2Device();

}  // namespace relume::io
