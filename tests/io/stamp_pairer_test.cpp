// StampPairer against AssociateStamps, the batch pairing of a whole log, on jittered streams in
// shuffled arrival orders.
#include "lib/io/stamp_pairer.h"

#include <algorithm>
#include <random>

#include <gtest/gtest.h>

#include "lib/io/rgbd_dataset.h"

namespace relume::io {
namespace {

TEST(StampPairer, MatchesTheBatchPairingWhateverTheArrivalOrder) {
  std::mt19937 rng(11);
  const int64_t period = 33'333'333, max_diff = 10'000'000;
  for (int trial = 0; trial < 20; ++trial) {
    std::vector<int64_t> color, depth;
    std::uniform_int_distribution<int64_t> jitter(-9'000'000, 9'000'000);
    std::bernoulli_distribution miss(0.1);
    for (int i = 0; i < 60; ++i) {
      const int64_t t = 1'000'000'000 + i * period;
      if (!miss(rng)) color.push_back(t);
      if (!miss(rng)) depth.push_back(t + jitter(rng));
    }
    std::vector<std::pair<size_t, size_t>> want = AssociateStamps(color, depth, max_diff);
    // Arrival: each stream in its own order (as one DDS writer delivers a topic), the two
    // interleaved at random, each message late by up to a few frames.
    struct Event {
      double at;
      bool is_color;
      int64_t t;
    };
    std::vector<Event> events;
    std::uniform_real_distribution<double> delay(0, 3.0 * period);
    double last = 0;
    for (int64_t t : color) events.push_back({last = std::max(last, t + delay(rng)), true, t});
    last = 0;
    for (int64_t t : depth) events.push_back({last = std::max(last, t + delay(rng)), false, t});
    std::stable_sort(events.begin(), events.end(),
                     [](const Event& a, const Event& b) { return a.at < b.at; });
    StampPairer<int64_t, int64_t> pairer(max_diff, false);
    std::vector<std::pair<int64_t, int64_t>> got;
    // Each payload is its stamp: a frame's depth_stamp_ns must be its depth's.
    auto take = [&](const auto& f) {
      EXPECT_EQ(f->depth_stamp_ns, f->depth);
      got.emplace_back(f->color, f->depth);
    };
    for (const Event& e : events) {
      e.is_color ? pairer.AddColor(e.t, e.t) : pairer.AddDepth(e.t, e.t);
      while (auto f = pairer.Next()) take(f);
    }
    pairer.Flush();
    while (auto f = pairer.Next()) take(f);
    ASSERT_EQ(got.size(), want.size()) << "trial " << trial;
    for (size_t k = 0; k < want.size(); ++k) {
      EXPECT_EQ(got[k].first, color[want[k].first]);
      EXPECT_EQ(got[k].second, depth[want[k].second]);
    }
    EXPECT_EQ(pairer.dropped_color(), color.size() - want.size());
  }
}

TEST(StampPairer, WaitsForThePoseAndTakesTheNearest) {
  StampPairer<int, int> p(5, true);
  p.AddColor(100, 1);
  p.AddDepth(100, 2);
  EXPECT_FALSE(p.Next());  // the pose of stamp 100 may still come
  Eigen::Isometry3d a = Eigen::Isometry3d::Identity(), b = a;
  a.translation().x() = 1;
  b.translation().x() = 2;
  p.AddPose(97, a);
  EXPECT_FALSE(p.Next());
  p.AddPose(102, b);
  auto f = p.Next();
  ASSERT_TRUE(f && f->world_from_camera);
  EXPECT_EQ(f->world_from_camera->translation().x(), 2);  // 102 is nearer than 97
  // A frame whose pose never comes is settled by a later pose, without one.
  p.AddColor(200, 3);
  p.AddDepth(200, 4);
  p.AddPose(300, a);
  f = p.Next();
  ASSERT_TRUE(f);
  EXPECT_FALSE(f->world_from_camera);
}

// Exposures belong to the colour of exactly their stamp. A stream without any pairs as before;
// once one has come, a colour waits for an exposure at or after its stamp.
TEST(StampPairer, EachColourGetsTheExposureOfItsStampEvenWhenItComesLater) {
  using Pairer = StampPairer<int, int>;
  Pairer p(5, false);
  auto add = [&](int64_t t, int color) {
    p.AddColor(t, color);
    p.AddDepth(t, color + 1);
  };
  auto expect = [](const std::optional<Pairer::Frame>& f, int color, double exposure_s) {
    ASSERT_TRUE(f) << color;
    EXPECT_EQ(f->color, color);
    EXPECT_EQ(f->exposure_s, exposure_s) << color;
  };
  add(100, 1);
  expect(p.Next(), 1, 0.0);  // no exposure seen yet: nothing to wait for
  p.AddExposure(200, 0.01);
  add(200, 3);
  expect(p.Next(), 3, 0.01);
  // Colour and depth first, the exposure after: the frame waits for it.
  add(300, 5);
  EXPECT_FALSE(p.Next());
  p.AddExposure(299, 0.5);  // another stamp's: not this frame's, and older
  EXPECT_FALSE(p.Next());
  p.AddExposure(300, 0.02);
  expect(p.Next(), 5, 0.02);
  // A colour with none of its own is settled by the next frame's exposure, without one.
  add(400, 7);
  EXPECT_FALSE(p.Next());
  p.AddExposure(500, 0.03);
  expect(p.Next(), 7, 0.0);
  add(500, 9);
  expect(p.Next(), 9, 0.03);
  // At the end of a stream nothing waits; SettleOldest takes the exposure it has.
  add(600, 11);
  p.AddExposure(600, 0.04);
  add(700, 13);
  expect(p.SettleOldest(), 11, 0.04);
  EXPECT_FALSE(p.Next());
  p.Flush();
  expect(p.Next(), 13, 0.0);
}

// A stream that stalls is bounded by settling the oldest frame early.
TEST(StampPairer, SettleOldestTakesWhatIsThereOrDrops) {
  StampPairer<int, int> p(5, false);
  p.AddDepth(10, 1);
  EXPECT_FALSE(p.SettleOldest());  // no colour: the depth goes
  EXPECT_EQ(p.dropped_depth(), 1u);
  EXPECT_EQ(p.held(), 0u);
  p.AddColor(100, 2);
  p.AddDepth(98, 3);
  EXPECT_FALSE(p.Next());  // a nearer depth (up to 105) may still come
  auto f = p.SettleOldest();
  ASSERT_TRUE(f);
  EXPECT_EQ(f->depth, 3);
  EXPECT_EQ(f->stamp_ns, 100);
  EXPECT_EQ(f->depth_stamp_ns, 98);
  p.AddColor(200, 4);  // its depth never comes
  EXPECT_FALSE(p.SettleOldest());
  EXPECT_EQ(p.dropped_color(), 1u);
  EXPECT_EQ(p.held(), 0u);
}

}  // namespace
}  // namespace relume::io
