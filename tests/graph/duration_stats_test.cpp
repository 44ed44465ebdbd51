#include "lib/graph/duration_stats.h"

#include <random>

#include <gtest/gtest.h>

#include "lib/core/stats.h"

namespace relume::graph {
namespace {

std::vector<double> Durations(size_t n, unsigned seed) {
  std::mt19937 rng(seed);
  std::lognormal_distribution<double> d(1.0, 0.8);  // ms, a long right tail
  std::vector<double> v(n);
  for (auto& x : v) x = d(rng);
  return v;
}

TEST(DurationStats, ExactOverTheFirstCallsAndWithinOnePercentAfter) {
  const auto v = Durations(200000, 1);
  DurationStats s;
  std::vector<double> seen;
  for (double x : v) {
    s.Add(x);
    seen.push_back(x);
    if (seen.size() == DurationStats::kExactCalls) {
      for (double q : {0.5, 0.9, 0.99}) EXPECT_EQ(s.Percentile(q), core::Percentile(seen, q));
    }
  }
  for (double q : {0.01, 0.5, 0.9, 0.99, 0.999}) {
    const double exact = core::Percentile(v, q);
    EXPECT_NEAR(s.Percentile(q), exact, 0.01 * exact) << q;
  }
  double total = 0, max = 0;
  for (double x : v) total += x, max = std::max(max, x);
  EXPECT_EQ(s.count(), v.size());
  EXPECT_DOUBLE_EQ(s.max_ms(), max);
  EXPECT_NEAR(s.total_ms(), total, 1e-9 * total);
}

TEST(DurationStats, EachWindowSummarisesItsOwnCalls) {
  auto v = Durations(5500, 2);
  for (size_t i = 3000; i < 4000; ++i) v[i] *= 10;  // a slow stretch, in window 3
  DurationStats s;
  for (double x : v) s.Add(x);
  ASSERT_EQ(s.windows().size(), 5u);  // the last 500 calls are an open window
  for (size_t w = 0; w < 5; ++w) {
    const std::vector<double> slice(v.begin() + w * 1000, v.begin() + (w + 1) * 1000);
    EXPECT_EQ(s.windows()[w].first_call, w * 1000);
    EXPECT_EQ(s.windows()[w].p99_ms, core::Percentile(slice, 0.99));
    EXPECT_EQ(s.windows()[w].p50_ms, core::Percentile(slice, 0.5));
  }
  EXPECT_GT(s.windows()[3].p50_ms, 5 * s.windows()[2].p50_ms);
}

TEST(DurationStats, NonFiniteAndNegativeDurationsCountAsZero) {
  DurationStats s;
  s.Add(std::nan(""));
  s.Add(-1);
  s.Add(2);
  EXPECT_EQ(s.count(), 3u);
  EXPECT_EQ(s.total_ms(), 2);
  EXPECT_EQ(s.Percentile(0.5), 0);
}

}  // namespace
}  // namespace relume::graph
