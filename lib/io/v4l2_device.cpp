#include "lib/io/v4l2_device.h"

#include <fcntl.h>
#include <poll.h>
#include <sys/ioctl.h>
#include <sys/mman.h>
#include <unistd.h>

#include <cerrno>
#include <mutex>

namespace relume::io {
namespace {

class KernelV4l2Device final : public V4l2Device {
 public:
  ~KernelV4l2Device() override { Close(); }
  int Open(const std::string& path) override {
    fd_ = ::open(path.c_str(), O_RDWR | O_NONBLOCK | O_CLOEXEC);
    return fd_ < 0 ? -1 : 0;
  }
  int Ioctl(unsigned long request, void* arg) override {
    int r;
    do {
      r = ::ioctl(fd_, request, arg);
    } while (r == -1 && errno == EINTR);
    return r;
  }
  int Poll(int timeout_ms, short* revents) override {
    pollfd pfd{fd_, POLLIN, 0};
    int r;
    do {
      r = ::poll(&pfd, 1, timeout_ms);
    } while (r < 0 && errno == EINTR);
    *revents = pfd.revents;
    return r;
  }
  void* Map(size_t length, off_t offset) override {
    return ::mmap(nullptr, length, PROT_READ | PROT_WRITE, MAP_SHARED, fd_, offset);
  }
  void Unmap(void* start, size_t length) override { ::munmap(start, length); }
  void Close() override {
    if (fd_ >= 0) ::close(fd_);
    fd_ = -1;
  }

 private:
  int fd_ = -1;
};

std::mutex g_factory_mutex;
V4l2DeviceFactory g_factory;

}  // namespace

std::unique_ptr<V4l2Device> MakeKernelV4l2Device() {
  return std::make_unique<KernelV4l2Device>();
}

V4l2DeviceFactory SetV4l2DeviceFactoryForTesting(V4l2DeviceFactory factory) {
  std::lock_guard<std::mutex> lock(g_factory_mutex);
  std::swap(g_factory, factory);
  return factory;
}

std::unique_ptr<V4l2Device> MakeV4l2Device() {
  std::lock_guard<std::mutex> lock(g_factory_mutex);
  return g_factory ? g_factory() : MakeKernelV4l2Device();
}

}  // namespace relume::io
