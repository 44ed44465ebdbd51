// The per-frame photometric gain against a learned field, and the robust update, on synthetic
// planes whose radiance is known.
#include "lib/illum/frame_gain.h"

#include <cmath>
#include <iostream>
#include <random>

#include <gtest/gtest.h>

#include "lib/core/param_error.h"
#include "lib/core/sample_flags.h"
#include "tests/illum/synthetic.h"

namespace relume::illum {
namespace {

using test::PlaneSamples;

const Eigen::Vector3d kX = Eigen::Vector3d::UnitX(), kY = Eigen::Vector3d::UnitY();

// A textured plane: the gain must come out of ratios over many different radiances.
Eigen::Vector3f Texture(double u, double v) {
  const double t = 0.35 + 0.25 * std::sin(40 * u) * std::cos(27 * v);
  return Eigen::Vector3f(static_cast<float>(t), static_cast<float>(0.8 * t),
                         static_cast<float>(0.6 * t + 0.05));
}

test::SampleArrays Frame(std::mt19937& rng, const Eigen::Vector3f& gain, double noise = 0.005) {
  return PlaneSamples(
      Eigen::Vector3d::Zero(), kX, kY, 0.15, 0.004,
      [&](double u, double v) { return Eigen::Vector3f(Texture(u, v).cwiseProduct(gain)); }, noise,
      rng);
}

// Mean of the field over the plane's centre, per channel, over the texture's mean there.
Eigen::Vector3d FieldScale(const IlluminationLearner& l) {
  Eigen::Vector3d sum_field = Eigen::Vector3d::Zero(), sum_true = Eigen::Vector3d::Zero();
  for (double u = -0.1; u <= 0.1; u += 0.005) {
    for (double v = -0.1; v <= 0.1; v += 0.005) {
      Eigen::Vector3d L;
      if (!l.Query(Eigen::Vector3d(u, v, 0), Eigen::Vector3f::UnitZ(), &L)) continue;
      sum_field += L;
      sum_true += Texture(u, v).cast<double>();
    }
  }
  return sum_field.cwiseQuotient(sum_true);
}

// Eight frames of the plane at gain 1.
void LearnAtGainOne(IlluminationLearner* l, std::mt19937* rng) {
  for (int f = 0; f < 8; ++f) l->LearnFrame(Frame(*rng, Eigen::Vector3f::Ones()).Batch());
}

TEST(FrameGain, RecoversAKnownExposureStepDespiteOutliers) {
  IlluminationLearner l;
  std::mt19937 rng(3);
  LearnAtGainOne(&l, &rng);
  // Exposure up by 1.6 and the white balance off (blue down): gain (1.6, 1.44, 1.28).
  const Eigen::Vector3f step(1.6f, 1.44f, 1.28f);
  test::SampleArrays s = Frame(rng, step);
  // One sample in ten from the wrong surface: four times too bright or a tenth as bright.
  std::bernoulli_distribution wrong(0.1), brighter(0.5);
  for (auto& y : s.y) {
    if (wrong(rng)) y *= brighter(rng) ? 4.0f : 0.1f;
  }
  const FrameGain g = EstimateFrameGain(*l.Snapshot(), s.Batch(), 1.0);
  ASSERT_TRUE(g.estimated);
  std::cout << "[ figures  ] gain (" << g.gain.transpose() << ") against (" << step.transpose()
            << "), " << g.kept << " of " << g.compared << " samples kept\n";
  for (int c = 0; c < 3; ++c) EXPECT_NEAR(g.gain[c] / step[c], 1.0, 0.01) << "channel " << c;
  EXPECT_GT(g.compared, 2000u);
  EXPECT_LT(g.kept, g.compared * 95 / 100) << "the wrong samples were left out";
}

// Samples are taken in runs spread over the frame; a frame that is usable only in one stretch
// (the rest saturated) still gives its samples, in longer runs.
TEST(FrameGain, AFrameUsableInOneStretchStillGivesItsSamples) {
  IlluminationLearner l;
  std::mt19937 rng(4);
  LearnAtGainOne(&l, &rng);
  const Eigen::Vector3f step(1.3f, 1.2f, 1.1f);
  test::SampleArrays s = Frame(rng, step);
  s.flags.assign(s.x.size(), core::kSampleSaturated);
  const size_t usable = s.x.size() / 20;  // the last 5 %
  for (size_t i = s.x.size() - usable; i < s.x.size(); ++i) s.flags[i] = 0;
  const FrameGain g = EstimateFrameGain(*l.Snapshot(), s.Batch(), 1.0);
  ASSERT_TRUE(g.estimated);
  std::cout << "[ figures  ] " << g.compared << " compared of " << usable << " usable\n";
  EXPECT_GT(g.compared, std::min<size_t>(usable, 2048) * 3 / 4);
  for (int c = 0; c < 3; ++c) EXPECT_NEAR(g.gain[c] / step[c], 1.0, 0.01) << "channel " << c;
}

TEST(FrameGain, NoFieldOrTooFewSamplesGivesNoEstimate) {
  IlluminationLearner l;
  std::mt19937 rng(5);
  test::SampleArrays s = Frame(rng, Eigen::Vector3f::Ones());
  // Nothing learned yet: nothing to compare with.
  EXPECT_FALSE(EstimateFrameGain(*l.Snapshot(), s.Batch(), 1.0).estimated);
  l.LearnFrame(s.Batch());
  FrameGainParams p;
  p.min_samples = static_cast<int>(s.x.size()) + 1;
  const FrameGain g = EstimateFrameGain(*l.Snapshot(), s.Batch(), 1.0, p);
  EXPECT_FALSE(g.estimated);
  EXPECT_EQ(g.gain, Eigen::Vector3d::Ones());
  // A frame that saturates everywhere carries no ratio.
  EXPECT_FALSE(EstimateFrameGain(*l.Snapshot(), s.Batch(), 0.05).estimated);
  FrameGainParams bad;
  bad.max_gain = 1.0;
  EXPECT_THROW(Validate(bad), core::ParamError);
  FrameGainParams no_runs;
  no_runs.run_samples = 0;
  EXPECT_THROW(Validate(no_runs), core::ParamError);
}

// A source the camera clips, in a strip of the plane, with a steep halo round it: the models that
// straddle its edge fit a ramp from the clipped level down to the halo, which reaches into the
// halo and reads it too bright there, and the halo's samples are the brightest the ratio of sums
// takes. Without leaving out the blends with a model that learned a clipped sample, the fit reads
// 0.9 to 1.2 % low here (room_c: 9 % low by its second frame).
TEST(FrameGain, ModelsThatLearnedClippedSamplesDoNotBiasTheFit) {
  auto strip = [](double u, double v, const Eigen::Vector3f& gain) {
    const float halo = static_cast<float>(0.5 * std::exp(-(std::abs(u) - 0.03) / 0.015));
    const Eigen::Vector3f truth =
        std::abs(u) < 0.03
            ? Eigen::Vector3f::Constant(5.0f)
            : Eigen::Vector3f(0.5f * Texture(u, v) + Eigen::Vector3f::Constant(halo));
    return Eigen::Vector3f(truth.cwiseProduct(gain).cwiseMin(1.0f));
  };
  auto frame = [&](std::mt19937& rng, const Eigen::Vector3f& gain) {
    test::SampleArrays s = PlaneSamples(
        Eigen::Vector3d::Zero(), kX, kY, 0.15, 0.004,
        [&](double u, double v) { return strip(u, v, gain); }, 0.005, rng);
    s.flags.resize(s.x.size());
    for (size_t i = 0; i < s.x.size(); ++i) {
      s.flags[i] = std::abs(s.x[i].x()) < 0.03 ? core::kSampleSaturated : 0;
    }
    return s;
  };
  IlluminationLearner l;
  std::mt19937 rng(17);
  for (int f = 0; f < 8; ++f) l.LearnFrame(frame(rng, Eigen::Vector3f::Ones()).Batch());
  const Eigen::Vector3f step(1.2f, 1.1f, 1.0f);
  const FrameGain g = EstimateFrameGain(*l.Snapshot(), frame(rng, step).Batch(), 1.0);
  ASSERT_TRUE(g.estimated);
  std::cout << "[ figures  ] gain (" << g.gain.transpose() << ") against (" << step.transpose()
            << "), " << g.kept << " of " << g.compared << " samples kept\n";
  for (int c = 0; c < 3; ++c) EXPECT_NEAR(g.gain[c] / step[c], 1.0, 0.004) << "channel " << c;
}

// The tracker applies nothing until a fit is off by more than activation_step. A frame that shows
// only what the field has not seen cannot be compared: the tracker keeps the last gain for it (an
// exposure moves by a step per frame), and a fit within min_step of the gain it holds leaves that
// gain as it is.
TEST(FrameGain, TrackerHoldsTheLastGainWhereAFrameCannotBeCompared) {
  IlluminationLearner l;
  std::mt19937 rng(11);
  for (int f = 0; f < 4; ++f) l.LearnFrame(Frame(rng, Eigen::Vector3f::Ones()).Batch());
  FrameGainTracker tracker;
  EXPECT_EQ(tracker.Next(nullptr, Frame(rng, Eigen::Vector3f::Ones()).Batch(), 1.0).gain,
            Eigen::Vector3d::Ones())
      << "nothing learned yet: the first frames fix the scale";
  // 4 % off, within what a held exposure's fits err by: no gain yet.
  FrameGain g =
      tracker.Next(l.Snapshot().get(), Frame(rng, Eigen::Vector3f::Constant(1.04f)).Batch(), 10.0);
  EXPECT_TRUE(g.estimated);
  EXPECT_FALSE(tracker.active());
  EXPECT_EQ(g.gain, Eigen::Vector3d::Ones());
  const Eigen::Vector3f step(1.5f, 1.5f, 1.5f);
  g = tracker.Next(l.Snapshot().get(), Frame(rng, step).Batch(), 10.0);
  EXPECT_TRUE(tracker.active());
  ASSERT_TRUE(g.estimated);
  EXPECT_NEAR(g.gain[1], 1.5, 0.01);
  // A wall 2 m away, which the field has never seen.
  test::SampleArrays elsewhere = PlaneSamples(
      Eigen::Vector3d(0, 0, 2), kX, kY, 0.15, 0.004,
      [](double, double) { return Eigen::Vector3f::Constant(0.3f); }, 0.005, rng);
  g = tracker.Next(l.Snapshot().get(), elsewhere.Batch(), 10.0);
  EXPECT_FALSE(g.estimated);
  EXPECT_EQ(g.gain, tracker.gain());
  EXPECT_NEAR(g.gain[1], 1.5, 0.01) << "held, not reset to 1";
  // 0.3 % brighter than the gain held: inside the dead band.
  const Eigen::Vector3d held = tracker.gain();
  g = tracker.Next(l.Snapshot().get(), Frame(rng, (held * 1.003).cast<float>()).Batch(), 10.0);
  EXPECT_EQ(g.gain, held);
}

// The learner fed frames of an auto-exposing camera: without the gain it learns the last frames'
// scale; with it, every frame is brought to the first one's, and the field keeps the true scale.
TEST(FrameGain, DividingFramesByTheirGainKeepsTheFieldAtTheFirstFramesScale) {
  auto run = [](bool use_gain) {
    IlluminationLearner l;
    std::mt19937 rng(7);
    double worst = 0;
    for (int f = 0; f < 30; ++f) {
      // The camera's gain creeps up to 1.9 times the first frame's, green faster than the rest.
      const float e = 1.0f + 0.03f * static_cast<float>(f);
      const Eigen::Vector3f truth(e, e * (1.0f + 0.003f * static_cast<float>(f)), e);
      test::SampleArrays s = Frame(rng, truth);
      SampleBatch b = s.Batch();
      std::vector<Eigen::Vector3f> scaled(b.count);
      if (use_gain && l.models() > 0) {
        const FrameGain g = EstimateFrameGain(*l.Snapshot(), b, 10.0);
        if (g.estimated) {
          const Eigen::Vector3d rel = truth.cast<double>();  // first frame's gain is 1
          worst = std::max(
              worst, (g.gain.cwiseQuotient(rel) - Eigen::Vector3d::Ones()).cwiseAbs().maxCoeff());
          ApplyFrameGain(g, b, scaled.data());
          b.radiance = scaled.data();
        }
      }
      l.LearnFrame(b);
    }
    return std::make_pair(FieldScale(l), worst);
  };
  const auto [with, worst] = run(true);
  const auto [without, unused] = run(false);
  std::cout << "[ figures  ] field scale with gains (" << with.transpose() << "), without ("
            << without.transpose() << "); worst gain error " << worst << "\n";
  for (int c = 0; c < 3; ++c) EXPECT_NEAR(with[c], 1.0, 0.02) << "channel " << c;
  EXPECT_LT(worst, 0.02);
  EXPECT_GT((without - Eigen::Vector3d::Ones()).cwiseAbs().maxCoeff(), 0.1)
      << "the sequence must be one that the gain matters for";
}

// A burst of outliers (a frame in which one sample in twenty came from a bright surface next to
// the one the mesh says, five times as bright) moves a settled plane by a bounded amount with the
// Huber weight, and by much more without it. That a real change is still followed is
// Learner.FollowsALightChangeThereAndLeavesTheRestAlone, under the same default.
TEST(RobustUpdate, ABurstOfOutliersBarelyMovesASettledModel) {
  auto run = [](double robust_k) {
    LearnerParams p;
    p.robust_k = robust_k;
    IlluminationLearner l(p);
    std::mt19937 rng(9);
    auto flat = [](double, double) { return Eigen::Vector3f::Constant(0.4f); };
    for (int f = 0; f < 20; ++f) {
      l.LearnFrame(
          PlaneSamples(Eigen::Vector3d::Zero(), kX, kY, 0.15, 0.004, flat, 0.01, rng).Batch());
    }
    test::SampleArrays burst =
        PlaneSamples(Eigen::Vector3d::Zero(), kX, kY, 0.15, 0.004, flat, 0.01, rng);
    std::bernoulli_distribution outlier(0.05);
    for (auto& y : burst.y) {
      if (outlier(rng)) y = Eigen::Vector3f::Constant(2.0f);
    }
    l.LearnFrame(burst.Batch());
    double sq = 0;
    int n = 0;
    for (double u = -0.12; u <= 0.12; u += 0.003) {
      for (double v = -0.12; v <= 0.12; v += 0.003) {
        Eigen::Vector3d L;
        if (!l.Query(Eigen::Vector3d(u, v, 0), Eigen::Vector3f::UnitZ(), &L)) continue;
        sq += (L.x() - 0.4) * (L.x() - 0.4);
        ++n;
      }
    }
    return std::sqrt(sq / std::max(n, 1));
  };
  const double robust = run(LearnerParams{}.robust_k), plain = run(0.0);  // the default
  std::cout << "[ figures  ] RMS error after the burst: Huber " << robust << ", plain " << plain
            << "\n";
  EXPECT_LT(robust, 0.004);
  EXPECT_GT(plain, 3 * robust);
}

}  // namespace
}  // namespace relume::illum
