#pragma once
// Test-only nodes. Each records what it publishes or receives in a TestLog, keyed by node name,
// so that tests can compare order, stamps and payload addresses.
//
//   test_source  out: out (ImageMsg)      params: count, period_ms, throw_at, endless, bgr, size,
//                                         free_ms (each message's release sleeps, as Enter/Exit)
//   test_relay   in: in  out: out         params: throw_at, sleep_ms, forwarding (forwards the
//                                         same pointer; with forwarding, declares it)
//   test_merge   in: a, b  out: out       records (stamp, port) in merge order
//   test_sink    in: in (ImageMsg)        params: sleep_ms
//   test_pose_sink in: in (PoseStamped)
//   test_samples_sink in: in (SurfaceSamples)   keeps every message (TestLog::Kept)
//   test_stubborn  out: out               a source whose one Tick sleeps 3 s, ignoring stop

#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

namespace relume::test {

struct LogEntry {
  int64_t stamp_ns;
  const void* payload;  // shared_ptr.get()
  const void* pixels;   // cv::Mat data
  std::string port;
};

class TestLog {
 public:
  static TestLog& Get();
  void Add(const std::string& node, LogEntry e);
  std::vector<LogEntry> Entries(const std::string& node);
  bool Flag(const std::string& node, const std::string& what);
  void SetFlag(const std::string& node, const std::string& what);
  // Messages a sink keeps alive for the test to read after the run.
  void Keep(const std::string& node, std::shared_ptr<const void> message);
  std::vector<std::shared_ptr<const void>> Kept(const std::string& node);
  // Brackets a test node's own work (never its publishing, which may wait on another node), so
  // that a test can see how many nodes worked at once.
  void Enter();
  void Exit();
  int MaxActive();
  void Clear();

 private:
  std::mutex mutex_;
  std::map<std::string, std::vector<LogEntry>> entries_;
  std::map<std::string, bool> flags_;
  std::map<std::string, std::vector<std::shared_ptr<const void>>> kept_;
  int active_ = 0, max_active_ = 0;
};

}  // namespace relume::test
