// Weighted RLS against the batch weighted least-squares answer, and its stability on stiff input.
#include "lib/illum/rls.h"

#include <cmath>
#include <random>

#include <gtest/gtest.h>
#include <Eigen/Dense>

#include "lib/illum/bandwidth.h"

namespace relume::illum {
namespace {

struct Sample {
  Eigen::Vector3d x, y;
  double w;
};

std::vector<Sample> LinearData(int n, std::mt19937& rng, double noise) {
  std::uniform_real_distribution<double> U(-0.05, 0.05), W(0.1, 1.0);
  std::normal_distribution<double> N(0, noise);
  const Eigen::Matrix3d truth =
      (Eigen::Matrix3d() << 0.3, 0.5, 0.7, 2.0, -1.0, 0.0, -3.0, 0.5, 4.0).finished();
  std::vector<Sample> v;
  for (int i = 0; i < n; ++i) {
    Sample s;
    s.x = Eigen::Vector3d(1, U(rng), U(rng));
    s.y = truth.transpose() * s.x + Eigen::Vector3d(N(rng), N(rng), N(rng));
    s.w = W(rng);
    v.push_back(s);
  }
  return v;
}

// The batch answer with exponential forgetting: A_n = l_n A_{n-1} + w x x^T, A_0 = P0^-1,
// b_n = l_n b_{n-1} + w x y^T, beta = A^-1 b, with the same l_n sequence the recursion uses.
Eigen::Matrix3d BatchWls(const std::vector<Sample>& data, const RlsParams& p) {
  Eigen::Matrix3d A = Eigen::Matrix3d::Identity() / p.p_initial, B = Eigen::Matrix3d::Zero();
  double lambda = p.lambda_initial;
  for (const auto& s : data) {
    const double l = p.weighted_forgetting ? std::pow(lambda, s.w) : lambda;
    A = l * A + s.w * s.x * s.x.transpose();
    B = l * B + s.w * s.x * s.y.transpose();
    lambda = p.lambda_tau * lambda + (1 - p.lambda_tau) * p.lambda_final;
  }
  return A.ldlt().solve(B);
}

TEST(Rls, MatchesBatchWeightedLeastSquaresWithoutForgetting) {
  std::mt19937 rng(1);
  RlsParams p;
  p.lambda_initial = p.lambda_final = 1.0;
  auto data = LinearData(400, rng, 0.01);
  RlsState s = RlsState::Initial(p);
  for (const auto& d : data) ASSERT_TRUE(RlsUpdate(&s, d.x, d.y, d.w, p));
  const Eigen::Matrix3d batch = BatchWls(data, p);
  EXPECT_LT((s.beta - batch).cwiseAbs().maxCoeff(), 1e-8) << "rls\n"
                                                          << s.beta << "\nbatch\n"
                                                          << batch;
}

TEST(Rls, MatchesBatchWithTheForgettingScheduleAndWeightedForgetting) {
  std::mt19937 rng(2);
  RlsParams p;  // 0.97 -> 0.9999, lambda^w
  // The bound on P is a deliberate departure from exact RLS (it only acts where P would exceed
  // p_max); lift it so that the recursion must equal the batch answer.
  p.p_max = 1e15;
  auto data = LinearData(600, rng, 0.02);
  RlsState s = RlsState::Initial(p);
  for (const auto& d : data) ASSERT_TRUE(RlsUpdate(&s, d.x, d.y, d.w, p));
  const Eigen::Matrix3d batch = BatchWls(data, p);
  EXPECT_LT((s.beta - batch).cwiseAbs().maxCoeff(), 1e-7) << "rls\n"
                                                          << s.beta << "\nbatch\n"
                                                          << batch;
  EXPECT_NEAR(s.lambda, p.lambda_final, 1e-4);
  // The batch answer itself is close to the truth.
  EXPECT_NEAR(s.beta(0, 0), 0.3, 0.01);
  EXPECT_NEAR(s.beta(1, 0), 2.0, 0.5);
}

TEST(Rls, ForgettingPowerMatchesPowOnAndOffItsSeries) {
  double worst = 0;
  for (double lambda : {0.5, 0.9, 0.95, 0.96, 0.97, 0.99, 0.999, 0.9999, 1.0}) {
    for (double w : {1e-6, 0.01, 0.1, 0.37, 0.5, 0.9, 1.0, 1.5}) {
      const double exact = std::pow(lambda, w);
      worst = std::max(worst, std::abs(ForgettingPower(lambda, w) - exact) / exact);
    }
  }
  EXPECT_LT(worst, 1e-11);
}

bool SymmetricPositiveDefinite(const Eigen::Matrix3d& P) {
  return (P - P.transpose()).norm() <= 1e-12 * P.norm() &&
         Eigen::LLT<Eigen::Matrix3d>(P).info() == Eigen::Success;
}

TEST(RlsStability, AMillionUpdatesAtOnePointStayBounded) {
  RlsParams p;
  RlsState s = RlsState::Initial(p);
  const Eigen::Vector3d x(1, 0, 0);  // every sample at the model centre: slopes never excited
  for (int i = 0; i < 1000000; ++i) RlsUpdate(&s, x, Eigen::Vector3d(0.5, 0.25, 0.125), 1.0, p);
  EXPECT_TRUE(s.P.allFinite());
  EXPECT_TRUE(SymmetricPositiveDefinite(s.P));
  EXPECT_LE(s.P.eigenvalues().real().maxCoeff(), p.p_max * (1 + 1e-9)) << "covariance wound up";
  EXPECT_NEAR(s.beta(0, 0), 0.5, 1e-9);
  EXPECT_NEAR(s.beta(0, 2), 0.125, 1e-9);
  // No burst: one sample off-centre that agrees with the intercept leaves the slopes at zero,
  // and one that disagrees moves a slope by what a p_max prior allows (see below), not by the
  // delta / h of an unbounded P.
  const double h = 0.001, delta = 0.1;
  RlsUpdate(&s, Eigen::Vector3d(1, h, 0), Eigen::Vector3d(0.5, 0.25, 0.125), 1.0, p);
  EXPECT_LT(s.beta.row(1).cwiseAbs().maxCoeff(), 1e-6);
  const double k1 =
      s.P(1, 1) * h / (ForgettingPower(s.lambda, 1.0) + s.P(0, 0) + s.P(1, 1) * h * h);
  RlsUpdate(&s, Eigen::Vector3d(1, h, 0), Eigen::Vector3d(0.5 + delta, 0.25, 0.125), 1.0, p);
  EXPECT_LT(std::abs(s.beta(1, 0)), 0.1 * delta / h);
  EXPECT_NEAR(s.beta(1, 0), k1 * delta, 1e-3 * k1 * delta);
  EXPECT_TRUE(s.beta.allFinite());
}

// Ten million updates at the model's centre: the slopes are never excited, so without the
// eigenvalue clamp their variance grows as lambda^-n past any float (lambda^-1e7 = e^1000). With
// it, P stays at p_max there, and one later off-centre sample moves a slope by exactly what a
// p_max prior allows, K_1 = p_max h / (lambda + P_00 + p_max h^2), far below the 1 / h an
// unbounded P would give.
TEST(RlsStability, TenMillionUnexcitedUpdatesThenOneOffCentreSampleDoesNotBurst) {
  RlsParams p;
  RlsState s = RlsState::Initial(p);
  const Eigen::Vector3d x(1, 0, 0), y(0.5, 0.25, 0.125);
  int accepted = 0;
  for (int i = 0; i < 10000000; ++i) accepted += RlsUpdate(&s, x, y, 1.0, p);
  EXPECT_EQ(accepted, 10000000);
  ASSERT_TRUE(s.P.allFinite());
  ASSERT_TRUE(SymmetricPositiveDefinite(s.P));
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(s.P);
  EXPECT_LE(eig.eigenvalues().maxCoeff(), p.p_max * (1 + 1e-9));
  EXPECT_NEAR(s.beta(0, 0), 0.5, 1e-9);
  const double h = 0.001, delta = 0.1;
  const double lambda = ForgettingPower(s.lambda, 1.0);
  const double k1 = s.P(1, 1) * h / (lambda + s.P(0, 0) + s.P(1, 1) * h * h);
  EXPECT_NEAR(s.P(1, 1), p.p_max, 1e-6 * p.p_max);
  ASSERT_TRUE(
      RlsUpdate(&s, Eigen::Vector3d(1, h, 0), y + Eigen::Vector3d::Constant(delta), 1.0, p));
  EXPECT_NEAR(s.beta(1, 0), k1 * delta, 1e-6 * k1 * delta);
  EXPECT_LT(std::abs(s.beta(1, 0)), 0.1 * delta / h);  // an unbounded P: delta / h
  EXPECT_TRUE(s.beta.allFinite());
}

TEST(RlsStability, NegativeInfiniteAndTinyWeightsAreRefused) {
  RlsParams p;
  RlsState s = RlsState::Initial(p);
  RlsUpdate(&s, Eigen::Vector3d(1, 0.01, 0.02), Eigen::Vector3d(0.1, 0.2, 0.3), 1.0, p);
  const RlsState before = s;
  for (double w : {-1.0, -double{INFINITY}, double{INFINITY}, 0.5 * p.min_weight}) {
    EXPECT_FALSE(RlsUpdate(&s, Eigen::Vector3d(1, 0.02, 0), Eigen::Vector3d(0.4, 0.2, 0.3), w, p))
        << w;
  }
  EXPECT_EQ(s.beta, before.beta);
  EXPECT_EQ(s.P, before.P);
  EXPECT_EQ(s.updates, before.updates);
}

TEST(RlsStability, CollinearSamplesLeaveTheOtherSlopeAloneAndPBounded) {
  RlsParams p;
  RlsState s = RlsState::Initial(p);
  std::mt19937 rng(4);
  std::uniform_real_distribution<double> U(-0.05, 0.05);
  for (int i = 0; i < 200000; ++i) {
    const double u = U(rng);
    RlsUpdate(&s, Eigen::Vector3d(1, u, 0), Eigen::Vector3d::Constant(0.2 + 3.0 * u), 1.0, p);
  }
  EXPECT_TRUE(SymmetricPositiveDefinite(s.P));
  EXPECT_LE(s.P.eigenvalues().real().maxCoeff(), p.p_max * (1 + 1e-9));
  EXPECT_NEAR(s.beta(1, 0), 3.0, 1e-6);
  EXPECT_NEAR(s.beta(2, 0), 0.0, 1e-9);
}

TEST(RlsStability, NonFiniteInputIsRefusedAndLeavesTheState) {
  RlsParams p;
  RlsState s = RlsState::Initial(p);
  RlsUpdate(&s, Eigen::Vector3d(1, 0.01, 0.02), Eigen::Vector3d(0.1, 0.2, 0.3), 1.0, p);
  const RlsState before = s;
  EXPECT_FALSE(RlsUpdate(&s, Eigen::Vector3d(1, NAN, 0), Eigen::Vector3d(0.1, 0.2, 0.3), 1.0, p));
  EXPECT_FALSE(
      RlsUpdate(&s, Eigen::Vector3d(1, 0, 0), Eigen::Vector3d(INFINITY, 0.2, 0.3), 1.0, p));
  EXPECT_FALSE(RlsUpdate(&s, Eigen::Vector3d(1, 0, 0), Eigen::Vector3d(0.1, 0.2, 0.3), NAN, p));
  EXPECT_FALSE(RlsUpdate(&s, Eigen::Vector3d(1, 0, 0), Eigen::Vector3d(0.1, 0.2, 0.3), 0.0, p));
  EXPECT_EQ(s.beta, before.beta);
  EXPECT_EQ(s.P, before.P);
}

// A model's estimator as the learner keeps it: a frame's updates on the double state, then
// packed into float (PackedRls) until the next frame, against the same updates never packed.
// The inputs are the stiff ones a model meets: samples at one point off its centre (P is p_max
// across that direction and 1/n along it), samples along a diagonal of its tangent plane (one
// slope direction never excited), and samples at its centre. Their P spans up to ten decades,
// so float's rounding of each entry must not swamp the small eigenvalues.
struct PackedRun {
  double worst_beta = 0;     // largest |beta_packed - beta_double|, over every frame
  double worst_predict = 0;  // of the prediction at the samples' own points
  bool positive_definite = true;
};

PackedRun RunPacked(const std::vector<Sample>& data, int per_frame) {
  RlsParams p;
  RlsState exact = RlsState::Initial(p);
  PackedRls packed = PackedRls::Pack(exact);
  PackedRun run;
  for (size_t at = 0; at < data.size(); at += per_frame) {
    RlsState s = packed.Unpack();
    for (size_t i = at; i < std::min(data.size(), at + per_frame); ++i) {
      RlsUpdate(&s, data[i].x, data[i].y, data[i].w, p);
      RlsUpdate(&exact, data[i].x, data[i].y, data[i].w, p);
    }
    packed = PackedRls::Pack(s);
    const RlsState back = packed.Unpack();
    run.positive_definite &= SymmetricPositiveDefinite(back.P);
    run.worst_beta = std::max(run.worst_beta, (back.beta - exact.beta).cwiseAbs().maxCoeff());
    for (size_t i = at; i < std::min(data.size(), at + per_frame); ++i) {
      run.worst_predict =
          std::max(run.worst_predict,
                   (back.Predict(data[i].x) - exact.Predict(data[i].x)).cwiseAbs().maxCoeff());
    }
  }
  return run;
}

std::vector<Sample> StiffData(int n, std::mt19937& rng, int kind) {
  std::uniform_real_distribution<double> U(-0.005, 0.005), W(0.2, 1.0);
  std::normal_distribution<double> N(0, 0.01);
  const Eigen::Matrix3d truth =
      (Eigen::Matrix3d() << 0.3, 0.5, 0.7, 20.0, -10.0, 0.0, -30.0, 5.0, 40.0).finished();
  std::vector<Sample> v;
  for (int i = 0; i < n; ++i) {
    const double t = U(rng);
    const Eigen::Vector3d x = kind == 0   ? Eigen::Vector3d(1, 0.004, -0.003)  // one point
                              : kind == 1 ? Eigen::Vector3d(1, t, t)           // a diagonal
                                          : Eigen::Vector3d(1, 0, 0);          // the centre
    v.push_back({x, truth.transpose() * x + Eigen::Vector3d(N(rng), N(rng), N(rng)), W(rng)});
  }
  return v;
}

TEST(RlsPacked, FloatStorageTracksTheDoubleRecursionOnStiffInput) {
  for (int kind : {0, 1, 2}) {
    std::mt19937 rng(7 + kind);
    const auto data = StiffData(20000, rng, kind);
    const PackedRun run = RunPacked(data, 25);
    SCOPED_TRACE(kind == 0 ? "one point" : kind == 1 ? "a diagonal" : "the centre");
    std::printf("[ figures  ] %s: worst |beta| difference %g, prediction %g\n",
                kind == 0   ? "one point"
                : kind == 1 ? "a diagonal"
                            : "the centre",
                run.worst_beta, run.worst_predict);
    EXPECT_TRUE(run.positive_definite);
    EXPECT_LT(run.worst_predict, 1e-4);  // radiance is 0.3 to 1: 1e-4 is far below the noise
  }
}

// What a model file or a snapshot unpacks, packs back to the same bits.
TEST(RlsPacked, RepackingAnUnpackedStateChangesNothing) {
  std::mt19937 rng(3);
  RlsParams p;
  RlsState s = RlsState::Initial(p);
  for (const auto& d : StiffData(500, rng, 0)) RlsUpdate(&s, d.x, d.y, d.w, p);
  const PackedRls a = PackedRls::Pack(s);
  const PackedRls b = PackedRls::Pack(a.Unpack());
  for (int q = 0; q < 6; ++q) EXPECT_EQ(a.P[q], b.P[q]);
  for (int k = 0; k < 9; ++k) EXPECT_EQ(a.beta.data()[k], b.beta.data()[k]);
}

TEST(BandwidthStability, DrivenTowardsZeroStaysFiniteAndAboveTheFloor) {
  LocalModel m = MakeModel(Eigen::Vector3d::Zero(), Eigen::Vector3f::UnitZ(), 0.01, RlsParams{});
  BandwidthParams p;
  p.b_min = 1e-4;
  // Huge errors at the fringe and none at the centre push b down at every step.
  for (int i = 0; i < 100000; ++i) {
    const bool fringe = i % 2;
    UpdateBandwidth(&m, fringe ? 0.2 : 1.0, fringe ? 4 * m.b * m.b : 0.0, fringe ? 1e6 : 0.0,
                    0.9999, p);
    ASSERT_TRUE(std::isfinite(m.b));
  }
  EXPECT_GE(m.b, p.b_min);
  // With the gamma2 b^-4 penalty alone (no error signal) b grows, and the step stays clipped
  // even where b^-4 is astronomically large.
  LocalModel tiny = m;
  tiny.b = p.b_min;
  const double before = tiny.b;
  UpdateBandwidth(&tiny, 1.0, 0.0, 0.0, 0.9999, p);
  EXPECT_TRUE(std::isfinite(tiny.b));
  // The closed form of that step: g = (w / W) (-4 gamma2 b^-4), clipped, on log b.
  const double W = 0.9999 * m.traces.W + 1.0;
  const double step = std::clamp(p.learning_rate * 4 * p.gamma2 / std::pow(before, 4) / W,
                                 -p.max_log_step, p.max_log_step);
  ASSERT_GT(step, 1e-6);
  EXPECT_NEAR(tiny.b, before * std::exp(step), 1e-6 * before);  // b is stored in float
  EXPECT_GT(tiny.b, before);
}

TEST(BandwidthStability, ConstantBandwidthNeverMoves) {
  LocalModel m = MakeModel(Eigen::Vector3d::Zero(), Eigen::Vector3f::UnitZ(), 0.02, RlsParams{});
  BandwidthParams p;
  p.adaptive = false;
  for (int i = 0; i < 1000; ++i) UpdateBandwidth(&m, 0.5, 1e-4, 1.0, 0.999, p);
  EXPECT_EQ(m.b, 0.02f);
}

}  // namespace
}  // namespace relume::illum

namespace relume::illum {
namespace {

TEST(RlsClamp, ClampedCovarianceIsSymmetricToTheBitAndBounded) {
  // An ill-conditioned P with eigenvalues far above the bound and one at zero.
  Eigen::Matrix3d R =
      Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  Eigen::Matrix3d P = R * Eigen::Vector3d(3e7, 2.5e5, 0).asDiagonal() * R.transpose();
  P = (0.5 * (P + P.transpose())).eval();
  ClampCovariance(&P, 1e5);
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) EXPECT_EQ(P(i, j), P(j, i)) << i << "," << j;
  }
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(P);
  EXPECT_LE(eig.eigenvalues().maxCoeff(), 1e5 * (1 + 1e-9));
  EXPECT_GE(eig.eigenvalues().minCoeff(), 1e-7 * 0.99);  // 1e-12 p_max
}

// MayExceed decides whether the eigen-solve runs: it must never miss a P whose largest
// eigenvalue is above p_max (checked against the solver on random symmetric P of every
// conditioning), and it must pass over the state that made the trace test call the solve for
// nothing: a new model's two slopes near, but below, p_max.
TEST(RlsClamp, TheEigenSolveBoundNeverMissesAViolationAndSparesTwoSlopesBelowTheBound) {
  constexpr double kMax = 1e5;
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> unit(-1, 1), decade(-6, 0.3);
  int violations = 0, spared = 0;
  for (int t = 0; t < 20000; ++t) {
    const Eigen::Matrix3d R =
        Eigen::AngleAxisd(3.2 * unit(rng),
                          Eigen::Vector3d(unit(rng), unit(rng), unit(rng)).normalized())
            .toRotationMatrix();
    const Eigen::Vector3d l(kMax * std::pow(10, decade(rng)), kMax * std::pow(10, decade(rng)),
                            kMax * std::pow(10, decade(rng)));
    Eigen::Matrix3d P = R * l.asDiagonal() * R.transpose();
    P = (0.5 * (P + P.transpose())).eval();
    const double largest =
        Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(P).eigenvalues().maxCoeff();
    const bool may = MayExceed(P(0, 0), P(0, 1), P(0, 2), P(1, 1), P(1, 2), P(2, 2), kMax);
    if (largest > kMax) {
      ++violations;
      EXPECT_TRUE(may) << "missed a largest eigenvalue of " << largest << " at trial " << t;
    } else if (!may && P.trace() > kMax) {
      ++spared;
    }
  }
  EXPECT_GT(violations, 2000);  // the check saw many
  EXPECT_GT(spared, 100);       // and the bound is tighter than the trace alone
  // The intercept learned, the slopes at 0.6 p_max: trace 1.2 p_max, nothing to clamp.
  EXPECT_FALSE(MayExceed(1e-3, 1e-4, -1e-4, 0.6 * kMax, 0.01 * kMax, 0.6 * kMax, kMax));
  EXPECT_TRUE(MayExceed(1e-3, 1e-4, -1e-4, 1.001 * kMax, 0.0, 0.6 * kMax, kMax));
}

}  // namespace
}  // namespace relume::illum
