#pragma once
// Weighted recursive least squares with a forgetting factor (paper Eq. 6-7), in a numerically
// stable form (method.md section 3):
//   - P and beta in double; the covariance downdate P - (P x)(P x)^T / d computed on its six
//     distinct entries, so P is symmetric by construction (the Joseph form is algebraically the
//     same update for the optimal gain, at three times the work); a P that round-off has left
//     with a non-positive diagonal is repaired by the eigenvalue clamp below;
//   - forgetting by weight, lambda_eff = lambda^w, so that fringe samples (w -> 0) neither teach
//     nor forget, and do not inflate P;
//   - P bounded above by p_max (an eigenvalue clamp, as EFRA bounds it): directions no sample
//     excites (a static camera, collinear samples, samples at the centre) cannot wind up, so a
//     later sample cannot make the slopes burst;
//   - non-finite input is refused before it touches the state.
// The forgetting factor follows RFWR's schedule lambda <- tau lambda + (1 - tau) lambda_final.

#include <algorithm>
#include <cmath>
#include <cstdint>

#include <Eigen/Core>

#include "lib/illum/weight_exp.h"

namespace relume::illum {

struct RlsParams {
  double lambda_initial = 0.97;
  double lambda_final = 0.9999;
  double lambda_tau = 0.99;  // per update
  double p_initial = 1e5;    // P = p_initial I for a new model (the paper's 1e5)
  double p_max = 1e5;        // eigenvalue bound on P
  bool weighted_forgetting = true;
  double min_weight = 1e-6;  // smaller weights carry no information: skipped
};

// One model's estimator: xtilde = [1, u, v] -> y (three colour channels share P).
struct RlsState {
  Eigen::Matrix3d P = Eigen::Matrix3d::Identity();
  Eigen::Matrix3d beta =
      Eigen::Matrix3d::Zero();  // column c: [intercept, slope_u, slope_v] of channel c
  double lambda = 0.97;
  uint64_t updates = 0;

  static RlsState Initial(const RlsParams& p) {
    RlsState s;
    s.P = p.p_initial * Eigen::Matrix3d::Identity();
    s.lambda = p.lambda_initial;
    return s;
  }
  Eigen::Vector3d Predict(const Eigen::Vector3d& xtilde) const { return beta.transpose() * xtilde; }
};

// RlsState as a model stores it between frames: P, beta and lambda in float, P as its six
// distinct entries. Updates run on the unpacked double state, so a frame's samples accumulate at
// full precision and rounding happens once per model per frame. Each entry keeps its own
// relative precision (float's exponent spans P's twelve decades, from the p_max clamp down to a
// well-excited direction), so how far the rounding moves P's small eigenvalues does not depend
// on the units of u and v: tests/illum/rls_test.cpp runs the stiff cases through it.
struct PackedRls {
  float P[6] = {1, 0, 0, 1, 0, 1};  // (00, 01, 02, 11, 12, 22)
  Eigen::Matrix3f beta = Eigen::Matrix3f::Zero();
  float lambda = 0.97f;
  uint32_t updates = 0;

  static PackedRls Pack(const RlsState& s) {
    PackedRls p;
    p.P[0] = static_cast<float>(s.P(0, 0));
    p.P[1] = static_cast<float>(s.P(0, 1));
    p.P[2] = static_cast<float>(s.P(0, 2));
    p.P[3] = static_cast<float>(s.P(1, 1));
    p.P[4] = static_cast<float>(s.P(1, 2));
    p.P[5] = static_cast<float>(s.P(2, 2));
    p.beta = s.beta.cast<float>();
    p.lambda = static_cast<float>(s.lambda);
    p.updates = static_cast<uint32_t>(std::min<uint64_t>(s.updates, 0xffffffffu));
    return p;
  }
  RlsState Unpack() const {
    RlsState s;
    s.P << P[0], P[1], P[2], P[1], P[3], P[4], P[2], P[4], P[5];
    s.beta = beta.cast<double>();
    s.lambda = lambda;
    s.updates = updates;
    return s;
  }
  Eigen::Vector3d Predict(const Eigen::Vector3d& xtilde) const {
    return beta.cast<double>().transpose() * xtilde;
  }
};

// What one update saw: the learner's change detection and bandwidth step read it.
struct RlsStep {
  Eigen::Vector3d e = Eigen::Vector3d::Zero();  // a-priori error y - beta_old^T xtilde
  Eigen::Vector3d K = Eigen::Vector3d::Zero();  // gain, = w P_new xtilde; h = xtilde^T K
  double lambda_eff = 1;                        // the forgetting factor applied (lambda^w)
};

// lambda^w where 0 <= 1 - lambda <= 0.05 and 0 < w <= 1, by a short series exact to about
// 1e-11 relative: ln(1 - d) to d^7 (truncation d^8/8 < 5e-12), then exp(x) to x^6 for
// |x| <= 0.052, both in Estrin's scheme, because every update takes it on its critical path.
// A template, so that ReplayModels evaluates it on a vector of lanes with the same arithmetic.
template <class T>
[[gnu::always_inline]] inline T ForgettingSeries(T lambda, T w) {
  const T d = 1 - lambda;
  const T d2 = d * d, d4 = d2 * d2;
  const T ln = -d * ((1 + d / 2) + d2 * (1.0 / 3 + d / 4) + d4 * ((1.0 / 5 + d / 6) + d2 / 7));
  const T x = w * ln, x2 = x * x, x4 = x2 * x2;
  return (1 + x) + x2 * (1.0 / 2 + x / 6) + x4 * ((1.0 / 24 + x / 120) + x2 / 720);
}
inline bool ForgettingSeriesApplies(double lambda, double w) {
  const double d = 1 - lambda;
  return d >= 0 && d <= 0.05 && w > 0 && w <= 1;
}
// lambda^w: the series where it applies, std::exp and std::log otherwise.
inline double ForgettingPower(double lambda, double w) {
  if (!ForgettingSeriesApplies(lambda, w)) return std::exp(w * std::log(lambda));
  return ForgettingSeries(lambda, w);
}

// The eigenvalue clamp: P's eigenvalues into [1e-12 p_max, p_max]; rare, so out of line.
void ClampCovariance(Eigen::Matrix3d* P, double p_max);

// Whether the largest eigenvalue of the symmetric P (its six distinct entries) may exceed
// p_max: both the trace and Gershgorin's largest row sum bound it, and the eigen-solve runs only
// where neither rules it out. The trace alone is loose once two directions sit near p_max (a new
// model's slopes, before its samples have spread): over room_a at per-sample weights of 0.05 it
// asks for 10.8 million solves where 0.82 million clamp, as many as at weight 1.
// A template, so that ReplayModels takes the same decision on a vector of lanes.
template <class T>
[[gnu::always_inline]] inline auto MayExceed(T p00, T p01, T p02, T p11, T p12, T p22,
                                             double p_max) {
  const T a01 = SelectLanes(p01 < 0.0, -p01, p01), a02 = SelectLanes(p02 < 0.0, -p02, p02),
          a12 = SelectLanes(p12 < 0.0, -p12, p12);
  const T r0 = p00 + a01 + a02, r1 = p11 + a01 + a12, r2 = p22 + a02 + a12;
  return (p00 + p11 + p22 > p_max) & ((r0 > p_max) | (r1 > p_max) | (r2 > p_max));
}

// Returns false (state untouched) for non-finite input or a negligible weight. Inline: it runs
// once per (model, sample) pair, and the learner interleaves several models' updates.
inline bool RlsUpdate(RlsState* s, const Eigen::Vector3d& x, const Eigen::Vector3d& y, double w,
                      const RlsParams& p, RlsStep* step = nullptr) {
  if (!(w >= p.min_weight) || !std::isfinite(w) || !x.allFinite() || !y.allFinite()) return false;
  const double lambda = p.weighted_forgetting ? ForgettingPower(s->lambda, w) : s->lambda;
  // Written out, left to right: ReplayModels (model_replay.h) repeats this arithmetic lane by
  // lane, and is tested to agree to the bit.
  const Eigen::Matrix3d& P0 = s->P;
  Eigen::Vector3d Px;
  for (int i = 0; i < 3; ++i) Px[i] = P0(i, 0) * x[0] + P0(i, 1) * x[1] + P0(i, 2) * x[2];
  const double denom = lambda / w + (x[0] * Px[0] + x[1] * Px[1] + x[2] * Px[2]);
  if (!(denom > 0) || !std::isfinite(denom)) return false;
  const Eigen::Vector3d K = Px * (1 / denom);  // = w P_new x  (Eq. 7's gain)
  Eigen::Vector3d e;
  for (int c = 0; c < 3; ++c) {
    e[c] = y[c] - (s->beta(0, c) * x[0] + s->beta(1, c) * x[1] + s->beta(2, c) * x[2]);
  }
  // Eq. 6: (P - K (P x)^T) / lambda, one triangle, mirrored.
  const double inv_lambda = 1 / lambda;
  Eigen::Matrix3d P;
  for (int i = 0; i < 3; ++i) {
    for (int j = i; j < 3; ++j) P(i, j) = P(j, i) = (P0(i, j) - K[i] * Px[j]) * inv_lambda;
  }
  if (MayExceed(P(0, 0), P(0, 1), P(0, 2), P(1, 1), P(1, 2), P(2, 2), p.p_max) ||
      !(std::min({P(0, 0), P(1, 1), P(2, 2)}) > 0))
    ClampCovariance(&P, p.p_max);
  if (!P.allFinite()) return false;
  s->P = P;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) s->beta(r, c) += K[r] * e[c];  // Eq. 7
  }
  s->lambda = p.lambda_tau * s->lambda + (1 - p.lambda_tau) * p.lambda_final;
  ++s->updates;
  if (step) {
    step->e = e;
    step->K = K;
    step->lambda_eff = lambda;
  }
  return true;
}

}  // namespace relume::illum
