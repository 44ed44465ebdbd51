#pragma once
// Order statistics of timings and scores. Empty input gives 0, so that a report of nothing reads
// as nothing rather than failing.

#include <algorithm>
#include <cstddef>
#include <vector>

namespace relume::core {

// The value at quantile q in [0, 1], rounding to the nearest rank: q = 0.5 of 4 values is the
// third smallest.
inline double Percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  const size_t k = static_cast<size_t>(q * static_cast<double>(v.size() - 1) + 0.5);
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
  return v[k];
}

inline double Median(std::vector<double> v) {
  return Percentile(std::move(v), 0.5);
}

inline double Mean(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x;
  return v.empty() ? 0.0 : s / static_cast<double>(v.size());
}

}  // namespace relume::core
