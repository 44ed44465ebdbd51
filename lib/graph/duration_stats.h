#pragma once
// DurationStats: a node's call durations in memory that does not grow with the run. A rig runs
// for hours, so keeping every duration (8 bytes a call, per node) would grow without bound.
//   - count, total and max are exact;
//   - percentiles are exact over the first kExactCalls calls, and afterwards read from a log
//     histogram whose bins are 1 % wide (1 us to 1e7 ms), so within 1 %;
//   - every kWindowCalls calls close a window with its own p50, p99 and max (32 bytes a window):
//     how latency drifts over a long run.

#include <cstddef>
#include <cstdint>
#include <vector>

namespace relume::graph {

class DurationStats {
 public:
  static constexpr size_t kExactCalls = 4096;
  static constexpr size_t kWindowCalls = 1000;
  struct Window {
    uint64_t first_call = 0;
    double p50_ms = 0, p99_ms = 0, max_ms = 0;
  };

  void Add(double ms);
  uint64_t count() const { return count_; }
  double total_ms() const { return total_ms_; }
  double max_ms() const { return max_ms_; }
  double Percentile(double q) const;
  const std::vector<Window>& windows() const { return windows_; }

 private:
  static int Bin(double ms);
  static double BinValue(int bin);
  uint64_t count_ = 0;
  double total_ms_ = 0, max_ms_ = 0;
  std::vector<double> exact_;        // the first kExactCalls durations
  std::vector<uint32_t> histogram_;  // all durations, once count_ passes kExactCalls
  std::vector<double> window_;       // the open window
  std::vector<Window> windows_;
};

}  // namespace relume::graph
