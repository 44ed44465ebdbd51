// The confidence image's per-point values, on planes with known radiance: unseen reads 0, and
// what is scanned rises with each frame towards 1.
#include "lib/illum/confidence.h"

#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "lib/illum/illumination_learner.h"
#include "tests/illum/synthetic.h"

namespace relume::illum {
namespace {

const Eigen::Vector3d kX = Eigen::Vector3d::UnitX(), kY = Eigen::Vector3d::UnitY();

// Mean confidence over a grid on the patch centred at origin (z = 0, normal +z).
double MeanConfidence(IlluminationLearner& l, const Eigen::Vector3d& origin, double half) {
  std::vector<Eigen::Vector3f> x, n;
  for (double u = -half; u <= half; u += 0.01) {
    for (double v = -half; v <= half; v += 0.01) {
      x.push_back((origin + Eigen::Vector3d(u, v, 0)).cast<float>());
      n.push_back(Eigen::Vector3f::UnitZ());
    }
  }
  std::vector<float> c(x.size());
  ConfidenceBatch(*l.Snapshot(), x.data(), n.data(), x.size(), c.data());
  double sum = 0;
  for (float v : c) {
    EXPECT_TRUE(v >= 0 && v <= 1) << v;
    sum += v;
  }
  return sum / c.size();
}

TEST(Confidence, UnseenReadsZeroAndAScannedRegionRisesFrameByFrame) {
  IlluminationLearner l;
  std::mt19937 rng(3);
  const Eigen::Vector3d seen(0, 0, 0), later(2, 0, 0);
  auto ramp = [](double u, double v) {
    return Eigen::Vector3f::Constant(static_cast<float>(0.3 + 0.5 * u - 0.2 * v));
  };
  for (int frame = 0; frame < 10; ++frame) {
    l.LearnFrame(test::PlaneSamples(seen, kX, kY, 0.15, 0.004, ramp, 0.01, rng).Batch());
  }
  const double scanned = MeanConfidence(l, seen, 0.12);
  EXPECT_GT(scanned, 0.5);
  EXPECT_EQ(MeanConfidence(l, later, 0.12), 0.0) << "no model has seen it";
  double before = 0;
  for (int frame = 0; frame < 10; ++frame) {
    l.LearnFrame(test::PlaneSamples(later, kX, kY, 0.15, 0.004, ramp, 0.01, rng).Batch());
    const double now = MeanConfidence(l, later, 0.12);
    EXPECT_GT(now, before) << "frame " << frame;
    before = now;
    if (frame == 0) {
      EXPECT_LT(now, 0.5 * scanned) << "one frame is not yet trusted";
    }
  }
  EXPECT_GT(before, 0.8 * scanned);
}

TEST(Confidence, NoisyLightReadsLowerThanCleanLight) {
  // Same scanning, thirty times the noise: the residual term must tell them apart.
  auto confidence_with_noise = [](double noise) {
    IlluminationLearner l;
    std::mt19937 rng(5);
    for (int frame = 0; frame < 10; ++frame) {
      l.LearnFrame(test::PlaneSamples(
                       Eigen::Vector3d::Zero(), kX, kY, 0.15, 0.004,
                       [](double, double) { return Eigen::Vector3f::Constant(0.4f); }, noise, rng)
                       .Batch());
    }
    return MeanConfidence(l, Eigen::Vector3d::Zero(), 0.12);
  };
  EXPECT_LT(confidence_with_noise(0.3), 0.8 * confidence_with_noise(0.01));
}

TEST(Confidence, TheOnePassFeedbackMatchesEq4AndTheConfidenceExactly) {
  IlluminationLearner l;
  std::mt19937 rng(11);
  for (int frame = 0; frame < 3; ++frame) {
    l.LearnFrame(test::PlaneSamples(
                     Eigen::Vector3d::Zero(), kX, kY, 0.1, 0.004,
                     [](double u, double v) { return Eigen::Vector3f(0.2f + u, 0.3f, 0.4f - v); },
                     0.01, rng)
                     .Batch());
  }
  std::vector<Eigen::Vector3f> x, n;
  for (double u = -0.2; u <= 0.2; u += 0.01) {
    x.push_back(Eigen::Vector3f(u, 0.03f, 0));
    n.push_back(Eigen::Vector3f::UnitZ());
  }
  x.push_back(Eigen::Vector3f(NAN, 0, 0));
  n.push_back(Eigen::Vector3f::UnitZ());
  const auto field = l.Snapshot();
  std::vector<Eigen::Vector3f> L1(x.size()), L2(x.size());
  std::vector<float> c1(x.size()), c2(x.size());
  field->QueryBatch(x.data(), n.data(), x.size(), L1.data());
  ConfidenceBatch(*field, x.data(), n.data(), x.size(), c1.data());
  EstimateAndConfidenceBatch(*field, x.data(), n.data(), x.size(), L2.data(), c2.data());
  int answered = 0;
  for (size_t i = 0; i < x.size(); ++i) {
    for (int ch = 0; ch < 3; ++ch) {
      if (std::isnan(L1[i][ch])) {
        EXPECT_TRUE(std::isnan(L2[i][ch])) << i;
      } else {
        EXPECT_EQ(L1[i][ch], L2[i][ch]) << i;
      }
    }
    answered += !std::isnan(L1[i][0]);
    if (std::isnan(c1[i])) {
      EXPECT_TRUE(std::isnan(c2[i])) << i;
    } else {
      EXPECT_EQ(c1[i], c2[i]) << i;
    }
  }
  EXPECT_GT(answered, 10);
  EXPECT_LT(answered, static_cast<int>(x.size()) - 10) << "points off the patch too";
}

TEST(Confidence, ModelTermsFollowTheirClosedForm) {
  LocalModel m;
  m.traces.n = 16;  // the count term is 1/2
  m.traces.E = 3 * 0.0004f;
  m.rls.P[0] = 1.0;
  m.rls.beta(0, 0) = m.rls.beta(0, 1) = m.rls.beta(0, 2) = 0.19f;
  // r = sqrt(3 * 4e-4 / 3 * 1) / (0.19 + 0.01) = 0.1, so the error term is 1/2 too.
  EXPECT_NEAR(ModelConfidence(m), 0.25, 1e-6);
  m.rls.P[0] = 1e5;  // never excited: r grows by sqrt(1e5)
  EXPECT_NEAR(ModelConfidence(m), 0.5 * 0.1 / (0.1 + 0.1 * std::sqrt(1e5)), 1e-9);
  m.traces.E = NAN;
  EXPECT_EQ(ModelConfidence(m), 0.0);
}

}  // namespace
}  // namespace relume::illum
