#include "lib/graph/duration_stats.h"

#include <algorithm>
#include <cmath>

#include "lib/core/stats.h"

namespace relume::graph {
namespace {
constexpr double kMinMs = 1e-3;
constexpr double kStep = 1.01;  // bin width, as a ratio
const double kLogStep = std::log(kStep);
constexpr int kBins = 2100;  // 1e-3 * 1.01^2100 > 1e7 ms
}  // namespace

int DurationStats::Bin(double ms) {
  if (!(ms > kMinMs)) return 0;
  return std::min(kBins - 1, static_cast<int>(std::log(ms / kMinMs) / kLogStep) + 1);
}

double DurationStats::BinValue(int bin) {
  // The bin's geometric centre: within half a bin (0.5 %) of every duration in it.
  return bin == 0 ? kMinMs : kMinMs * std::pow(kStep, bin - 0.5);
}

void DurationStats::Add(double ms) {
  if (!std::isfinite(ms) || ms < 0) ms = 0;
  ++count_;
  total_ms_ += ms;
  max_ms_ = std::max(max_ms_, ms);
  if (exact_.size() < kExactCalls) {
    exact_.push_back(ms);
  } else {
    if (histogram_.empty()) {
      histogram_.assign(kBins, 0);
      for (double x : exact_) ++histogram_[Bin(x)];
    }
    ++histogram_[Bin(ms)];
  }
  window_.push_back(ms);
  if (window_.size() == kWindowCalls) {
    Window w;
    w.first_call = count_ - kWindowCalls;
    w.p50_ms = core::Percentile(window_, 0.5);
    w.p99_ms = core::Percentile(window_, 0.99);
    w.max_ms = *std::max_element(window_.begin(), window_.end());
    windows_.push_back(w);
    window_.clear();
  }
}

double DurationStats::Percentile(double q) const {
  if (count_ == 0) return 0;
  if (histogram_.empty()) return core::Percentile(exact_, q);
  // The same rank as core::Percentile, counted through the bins.
  const uint64_t k = static_cast<uint64_t>(q * static_cast<double>(count_ - 1) + 0.5);
  uint64_t seen = 0;
  for (int b = 0; b < kBins; ++b) {
    seen += histogram_[b];
    if (seen > k) return std::min(BinValue(b), max_ms_);
  }
  return max_ms_;
}

}  // namespace relume::graph
