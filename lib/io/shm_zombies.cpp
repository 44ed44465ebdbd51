#include "lib/io/shm_zombies.h"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <system_error>

namespace relume::io {
namespace {

namespace fs = std::filesystem;

// fastrtps_ followed by exactly 16 digits or lowercase letters, then "_el".
bool IsSegmentLock(const std::string& name) {
  static const std::string kPrefix = "fastrtps_", kSuffix = "_el";
  if (name.size() != kPrefix.size() + 16 + kSuffix.size()) return false;
  if (name.compare(0, kPrefix.size(), kPrefix) != 0) return false;
  if (name.compare(name.size() - kSuffix.size(), kSuffix.size(), kSuffix) != 0) return false;
  for (size_t i = kPrefix.size(); i < kPrefix.size() + 16; ++i) {
    const char c = name[i];
    if (!((c >= '0' && c <= '9') || (c >= 'a' && c <= 'z'))) return false;
  }
  return true;
}

double AgeSeconds(const struct stat& st) {
  const auto made = std::chrono::system_clock::time_point(
      std::chrono::seconds(st.st_mtim.tv_sec) + std::chrono::nanoseconds(st.st_mtim.tv_nsec));
  return std::chrono::duration<double>(std::chrono::system_clock::now() - made).count();
}

}  // namespace

ShmZombies RemoveZombieShmSegments(const std::string& dir, double min_age_s) {
  ShmZombies out;
  std::error_code ec;
  fs::directory_iterator it(dir, ec);
  if (ec) return out;
  for (; it != fs::directory_iterator(); it.increment(ec)) {
    if (ec) break;
    const std::string name = it->path().filename().string();
    if (!IsSegmentLock(name)) continue;
    const std::string lock_path = it->path().string();
    const std::string segment_path = lock_path.substr(0, lock_path.size() - 3);
    const int fd = ::open(lock_path.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd < 0) continue;
    struct stat st;
    // Held by its owner, or too young to tell: a live segment.
    if (::fstat(fd, &st) != 0 || AgeSeconds(st) < min_age_s ||
        ::flock(fd, LOCK_EX | LOCK_NB) != 0) {
      ::close(fd);
      continue;
    }
    // Ours now, so no participant can be opening it: the segment first, then its lock.
    struct stat seg;
    const bool has_segment = ::stat(segment_path.c_str(), &seg) == 0;
    if (has_segment && ::unlink(segment_path.c_str()) != 0) {
      ++out.skipped;
    } else {
      if (has_segment) {
        ++out.segments;
        out.bytes += static_cast<uintmax_t>(seg.st_size);
      }
      ::unlink(lock_path.c_str());
    }
    ::close(fd);
  }
  return out;
}

std::string Describe(const ShmZombies& z) {
  std::string s;
  if (z.segments > 0) {
    s = "removed " + std::to_string(z.segments) + " shared-memory segment" +
        (z.segments == 1 ? "" : "s") + " (" + std::to_string((z.bytes + 500000) / 1000000) +
        " MB) that dead DDS processes left in /dev/shm";
  }
  if (z.skipped > 0) {
    s += (s.empty() ? "" : "; ") + std::string("could not remove ") + std::to_string(z.skipped) +
         " that dead DDS processes left in /dev/shm";
  }
  return s;
}

}  // namespace relume::io
