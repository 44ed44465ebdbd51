#include "lib/io/durable_file.h"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <stdexcept>
#include <utility>

namespace relume::io {
namespace {

[[noreturn]] void Fail(const std::string& path, const std::string& what, int err) {
  throw std::runtime_error(path + ": " + what + ": " + std::strerror(err));
}

// Writes all of [data, data + n) or returns the errno of the failure (ENOSPC for a short write).
int WriteAll(int fd, const uint8_t* data, size_t n) {
  while (n > 0) {
    const ssize_t w = ::write(fd, data, n);
    if (w < 0) {
      if (errno == EINTR) continue;
      return errno;
    }
    if (w == 0) return ENOSPC;
    data += w;
    n -= static_cast<size_t>(w);
  }
  return 0;
}

}  // namespace

void WriteFileAtomically(const std::string& path, const std::vector<uint8_t>& bytes) {
  const std::string tmp = path + ".partial";
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) Fail(path, "cannot create", errno);
  int err = WriteAll(fd, bytes.data(), bytes.size());
  if (::close(fd) != 0 && err == 0) err = errno;
  if (err == 0 && ::rename(tmp.c_str(), path.c_str()) != 0) err = errno;
  if (err != 0) {
    ::unlink(tmp.c_str());
    Fail(path, "cannot write", err);
  }
}

AppendLog::AppendLog(const std::string& path) : path_(path) {
  fd_ = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_APPEND | O_CLOEXEC, 0644);
  if (fd_ < 0) Fail(path, "cannot write", errno);
}

AppendLog::~AppendLog() {
  if (fd_ >= 0) ::close(fd_);
}

AppendLog::AppendLog(AppendLog&& other) noexcept
    : path_(std::move(other.path_)),
      fd_(std::exchange(other.fd_, -1)),
      committed_bytes_(other.committed_bytes_),
      before_last_(other.before_last_) {}

AppendLog& AppendLog::operator=(AppendLog&& other) noexcept {
  if (this != &other) {
    if (fd_ >= 0) ::close(fd_);
    path_ = std::move(other.path_);
    fd_ = std::exchange(other.fd_, -1);
    committed_bytes_ = other.committed_bytes_;
    before_last_ = other.before_last_;
  }
  return *this;
}

void AppendLog::Append(const std::string& line) {
  if (fd_ < 0) throw std::runtime_error(path_ + ": not open");
  const std::string whole = line + "\n";
  const int err = WriteAll(fd_, reinterpret_cast<const uint8_t*>(whole.data()), whole.size());
  if (err != 0) {
    // A reader must never meet half a line: cut back to the last whole one.
    if (::ftruncate(fd_, static_cast<off_t>(committed_bytes_)) != 0) {
      Fail(path_, "cannot write, and cannot cut back a partial line", err);
    }
    Fail(path_, "cannot write", err);
  }
  before_last_ = committed_bytes_;
  committed_bytes_ += whole.size();
}

void AppendLog::RollBackLast() noexcept {
  if (fd_ < 0 || before_last_ == committed_bytes_) return;
  if (::ftruncate(fd_, static_cast<off_t>(before_last_)) == 0) committed_bytes_ = before_last_;
}

}  // namespace relume::io
