#pragma once
// Writes that a full disk, a removed folder or a crash cannot turn into a half-written file under
// its final name. A rig records for hours; when the disk fills, every frame already written must
// still read back, and the index must list exactly those frames.
//   - WriteFileAtomically: the bytes go to a temporary file beside the target, every write and
//     the close are checked, and only then is it renamed into place.
//   - AppendLog: a text file of whole lines. Each line is one write(2); a short or failed write
//     is rolled back (ftruncate to the last whole line) before the error is thrown, so a reader
//     never meets a partial line.
// Errors are std::runtime_error naming the file and the system's reason ("No space left on
// device").

#include <cstdint>
#include <string>
#include <vector>

namespace relume::io {

void WriteFileAtomically(const std::string& path, const std::vector<uint8_t>& bytes);

class AppendLog {
 public:
  AppendLog() = default;
  // Creates or truncates path.
  explicit AppendLog(const std::string& path);
  ~AppendLog();
  AppendLog(AppendLog&& other) noexcept;
  AppendLog& operator=(AppendLog&& other) noexcept;
  AppendLog(const AppendLog&) = delete;
  AppendLog& operator=(const AppendLog&) = delete;

  // Appends line and a newline.
  void Append(const std::string& line);
  // Removes the line the last Append added (once), for a record that spans several logs and
  // failed in a later one. Best effort: it is itself a write.
  void RollBackLast() noexcept;
  const std::string& path() const { return path_; }

 private:
  std::string path_;
  int fd_ = -1;
  uint64_t committed_bytes_ = 0;
  uint64_t before_last_ = 0;
};

}  // namespace relume::io
