// ReplayModels (lockstep lanes) against its one-model-at-a-time definition.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <stdexcept>
#include <vector>

#include "tests/illum/replay_workload.h"

namespace relume::illum {
namespace {

ReplayParams Params() {
  ReplayParams p;
  p.cos_gate = std::cos(p.gate.max_normal_angle_deg * M_PI / 180.0);
  p.change_ratio = 25;
  p.robust_k = 3;  // the Huber weight's lanes, tested where it acts often
  p.b_cap = 0.012;
  return p;
}

void ExpectSameModels(const std::vector<LocalModel>& a, const std::vector<LocalModel>& b) {
  ASSERT_EQ(a.size(), b.size());
  for (size_t k = 0; k < a.size(); ++k) {
    SCOPED_TRACE(k);
    // The same arithmetic in the same order: equal to the bit, not merely close.
    EXPECT_EQ(a[k].b, b[k].b);
    for (int q = 0; q < 6; ++q) EXPECT_EQ(a[k].rls.P[q], b[k].rls.P[q]);
    EXPECT_TRUE(a[k].rls.beta == b[k].rls.beta);
    EXPECT_EQ(a[k].rls.lambda, b[k].rls.lambda);
    EXPECT_EQ(a[k].rls.updates, b[k].rls.updates);
    EXPECT_EQ(a[k].traces.W, b[k].traces.W);
    EXPECT_EQ(a[k].traces.E, b[k].traces.E);
    EXPECT_EQ(a[k].traces.n, b[k].traces.n);
    EXPECT_EQ(a[k].surprises, b[k].surprises);
    EXPECT_EQ(a[k].resets, b[k].resets);
    EXPECT_EQ(a[k].saturated_samples, b[k].saturated_samples);
  }
}

// Every kernel this CPU has (each instruction set's lanes must give the same bits).
std::vector<ReplayIsa> Isas() {
  std::vector<ReplayIsa> v;
  for (auto isa : {ReplayIsa::kSse2, ReplayIsa::kAvx2, ReplayIsa::kAvx512})
    if (ReplayIsaSupported(isa)) v.push_back(isa);
  return v;
}

// Four frames of workload w, the light changing before the last, through the reference and
// through each kernel; all must agree to the bit. Returns the reference's models.
std::vector<LocalModel> ExpectKernelsEqualReference(const ReplayParams& p, test::ReplayWorkload w) {
  const ReplaySamples s = w.Samples();
  const size_t n = w.models.size();
  std::vector<LocalModel> ref;
  auto pr = w.Pointers(&ref);
  const test::ReplayWorkload start = w;
  for (int frame = 0; frame < 4; ++frame) {
    if (frame == 3) test::ChangeLight(&w, 11, 0.5f);  // s points into w's arrays
    ReplayModelsReference(p, s, pr.data(), w.list.data(), w.offset.data(), 0, n);
  }
  for (ReplayIsa isa : Isas()) {
    SCOPED_TRACE(ReplayIsaName(isa));
    test::ReplayWorkload v = start;
    const ReplaySamples sv = v.Samples();
    std::vector<LocalModel> lanes;
    auto pl = v.Pointers(&lanes);
    for (int frame = 0; frame < 4; ++frame) {
      if (frame == 3) test::ChangeLight(&v, 11, 0.5f);
      ReplayModels(p, sv, pl.data(), v.list.data(), v.offset.data(), 0, n, isa);
    }
    ExpectSameModels(ref, lanes);
  }
  return ref;
}

TEST(Replay, EveryKernelThisCpuHasIsTested) {
  EXPECT_TRUE(ReplayIsaSupported(ReplayIsa::kSse2));  // x86-64's baseline
  EXPECT_TRUE(ReplayIsaSupported(BestReplayIsa()));
  for (ReplayIsa isa : {ReplayIsa::kAvx2, ReplayIsa::kAvx512}) {
    if (!ReplayIsaSupported(isa)) {
      EXPECT_THROW(ReplayModels({}, {}, nullptr, nullptr, nullptr, 0, 0, isa),
                   std::invalid_argument);
    }
  }
  std::printf("replay kernels tested here:");
  for (ReplayIsa isa : Isas()) std::printf(" %s", ReplayIsaName(isa));
  std::printf(" (used: %s)\n", ReplayIsaName(BestReplayIsa()));
}

TEST(Replay, LanesEqualTheOneModelAtATimeDefinition) {
  const ReplayParams p = Params();
  // From 1 to 60 samples a model, so that lanes finish and refill at different steps; four
  // frames, the light changing before the last, so that the bandwidth steps, the eigenvalue
  // clamp and change resets all run.
  test::ReplayWorkload w = test::MakeReplayWorkload(203, 1, 60, 7, p.rls);
  const size_t n = w.models.size();
  const std::vector<LocalModel> ref = ExpectKernelsEqualReference(p, w);
  // The workload did exercise what it is meant to.
  size_t resets = 0, saturated = 0, stepped = 0;
  for (size_t k = 0; k < n; ++k) {
    resets += ref[k].resets;
    saturated += ref[k].saturated_samples > 0;
    stepped += ref[k].b != w.models[k].b;
  }
  EXPECT_GT(resets, 0u);
  EXPECT_GT(saturated, 0u);
  EXPECT_GT(stepped, n / 2);
}

// Samples weighted (the ray-caster's grazing weight): each pair's weight is the gated weight
// times the sample's, in every kernel as in the definition, and a weight that leaves the product
// below min_weight, or not finite, refuses the sample.
TEST(Replay, LanesEqualTheDefinitionWithSampleWeights) {
  const ReplayParams p = Params();
  test::ReplayWorkload w = test::MakeReplayWorkload(131, 1, 50, 9, p.rls);
  std::mt19937 rng(17);
  std::uniform_real_distribution<float> U(0.05f, 1.0f);
  w.weight.resize(w.position_world.size());
  for (size_t i = 0; i < w.weight.size(); ++i) {
    const int r = static_cast<int>(i % 97);
    w.weight[i] = r == 0 ? 0.0f : r == 1 ? NAN : r == 2 ? 1e-9f : r < 40 ? 1.0f : U(rng);
  }
  const size_t n = w.models.size();
  const std::vector<LocalModel> weighted = ExpectKernelsEqualReference(p, w);
  // The weights changed the result: the same workload unweighted ends elsewhere.
  test::ReplayWorkload plain = w;
  plain.weight.clear();
  const std::vector<LocalModel> unweighted = ExpectKernelsEqualReference(p, plain);
  size_t differ = 0;
  for (size_t k = 0; k < n; ++k) differ += weighted[k].rls.beta != unweighted[k].rls.beta;
  EXPECT_GT(differ, n / 2);
}

// The paths that the lanes leave to scalar code or to selects that room_a rarely takes: the
// forgetting factor's exp/log (lambda far from 1), steps past the series' range, bandwidths
// clamped at both bounds (with the float rounding's nextafter), error-normalised steps, and
// unweighted forgetting.
TEST(Replay, LanesEqualTheDefinitionOnTheRarePaths) {
  ReplayParams p = Params();
  p.rls.lambda_initial = 0.8;
  p.bandwidth.learning_rate = 3e3;
  p.bandwidth.max_log_step = 0.3;
  p.bandwidth.b_min = 0.0055;
  p.bandwidth.b_max = 0.0105;
  p.bandwidth.min_samples = 3;
  p.b_cap = 0.01;
  test::ReplayWorkload w = test::MakeReplayWorkload(97, 1, 50, 5, p.rls);
  const std::vector<LocalModel> ref = ExpectKernelsEqualReference(p, w);
  size_t at_min = 0, at_cap = 0;
  for (const LocalModel& m : ref) {
    at_min += m.b <= static_cast<float>(p.bandwidth.b_min) * 1.0001f;
    at_cap += m.b >= static_cast<float>(p.b_cap) * 0.9999f;
  }
  EXPECT_GT(at_min, 0u);
  EXPECT_GT(at_cap, 0u);
  p.bandwidth.normalize_by_error = true;
  p.rls.weighted_forgetting = false;
  p.change_ratio = 0;
  ExpectKernelsEqualReference(p, w);
}

// A change reset starts the count of clipped samples over with the rest of the model
// (LocalModel::SaturatedChannels compares it with traces.n): three frames all clipped, then the
// light changes everywhere and nothing clips; every kernel as the definition.
TEST(Replay, AChangeResetClearsTheClippedCount) {
  const ReplayParams p = Params();
  const test::ReplayWorkload start = test::MakeReplayWorkload(61, 20, 40, 9, p.rls);
  auto run = [&](const ReplayIsa* isa) {
    test::ReplayWorkload w = start;
    std::fill(w.flags.begin(), w.flags.end(), uint8_t{core::kSampleSaturated});
    const ReplaySamples s = w.Samples();  // points into w's arrays
    std::vector<LocalModel> out;
    auto ptr = w.Pointers(&out);
    for (int frame = 0; frame < 5; ++frame) {
      if (frame == 3) {
        test::ChangeLight(&w, 1, 0.5f);
        std::fill(w.flags.begin(), w.flags.end(), uint8_t{0});
      }
      if (isa) {
        ReplayModels(p, s, ptr.data(), w.list.data(), w.offset.data(), 0, out.size(), *isa);
      } else {
        ReplayModelsReference(p, s, ptr.data(), w.list.data(), w.offset.data(), 0, out.size());
      }
    }
    return out;
  };
  const std::vector<LocalModel> ref = run(nullptr);
  size_t reset = 0;
  for (const LocalModel& m : ref) {
    if (m.resets == 0) continue;
    ++reset;
    EXPECT_EQ(m.saturated_samples, 0u);
  }
  EXPECT_GT(reset, ref.size() / 2);
  for (ReplayIsa isa : Isas()) {
    SCOPED_TRACE(ReplayIsaName(isa));
    ExpectSameModels(ref, run(&isa));
  }
}

TEST(Replay, ResultDoesNotDependOnHowTheRangeIsSplit) {
  const ReplayParams p = Params();
  test::ReplayWorkload w = test::MakeReplayWorkload(150, 1, 40, 3, p.rls);
  const ReplaySamples s = w.Samples();
  std::vector<LocalModel> whole, split;
  auto pw = w.Pointers(&whole);
  auto ps = w.Pointers(&split);
  const size_t n = w.models.size();
  ReplayModels(p, s, pw.data(), w.list.data(), w.offset.data(), 0, n);
  // Ranges of 1, 2, 3, ... models, as threads might take them.
  for (size_t begin = 0, len = 1; begin < n; begin += len, ++len) {
    ReplayModels(p, s, ps.data(), w.list.data(), w.offset.data(), begin, std::min(n, begin + len),
                 ReplayIsa::kSse2);
  }
  ExpectSameModels(whole, split);
}

TEST(Replay, EmptyListsAndNonFiniteSamplesLeaveModelsUntouched) {
  const ReplayParams p = Params();
  test::ReplayWorkload w = test::MakeReplayWorkload(5, 3, 3, 1, p.rls);
  // Each model its own three samples, except model 1, which gets none; model 3's samples are
  // all non-finite.
  std::vector<uint32_t> offset = {0, 3, 3, 6, 9, 12};
  std::vector<uint32_t> list;
  for (int k : {0, 2, 3, 4}) list.insert(list.end(), &w.list[3 * k], &w.list[3 * k] + 3);
  for (int j = 6; j < 9; ++j) w.radiance[list[j]] = Eigen::Vector3f(NAN, 0, INFINITY);
  std::vector<LocalModel> out;
  auto ptr = w.Pointers(&out);
  ReplayModels(p, w.Samples(), ptr.data(), list.data(), offset.data(), 0, 5);
  EXPECT_EQ(out[1].rls.updates, 0u);
  EXPECT_EQ(out[3].rls.updates, 0u);
  EXPECT_TRUE(out[3].rls.beta.allFinite());
  EXPECT_EQ(out[0].rls.updates, 3u);
  EXPECT_EQ(out[2].rls.updates, 3u);
  EXPECT_EQ(out[4].rls.updates, 3u);
}

}  // namespace
}  // namespace relume::illum
