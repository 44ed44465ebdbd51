#pragma once
// Per-model bandwidth adaptation by stochastic gradient descent on Eq. 8,
//   J = sum_i (w_i / W) |y_i - yhat_i|^2 + gamma1 beta^T beta + gamma2 b^-4,
// after RFWR (Schaal & Atkeson 1998). Each sample contributes the stochastic gradient of the
// weighted mean squared error with respect to log b, using decayed memory traces of W and of the
// weighted mean error E:
//   d/db (sum w e^2 / W) = sum (dw/db) (e^2 - E) / W,   dw/db = w |xbar|^2 / b^3,
// so one sample's share of dJ/dlog b is g = (w / W) ((|xbar|^2 / b^2) (e^2 - E) - 4 gamma2 b^-4),
// and the step is -learning_rate * g (optionally divided by E, which keeps the minimiser but
// damps the signal to shrink where the fit is poor and E is large). The error
// used is the a-priori one (before the sample's own update), which is RFWR's leave-one-out
// residual e_cv. gamma1 beta^T beta depends on b only through the fit; its derivative is left
// out, as RFWR does for its ridge terms.
//
// RFWR's full derivative also keeps the fit's own dependence on w, through two more traces
// (H = sum w xt e_cv^T / (1 - h), R = sum w^2 |e_cv|^2 xt xt^T / (1 - h), 15 floats a model);
// it is left out, for accuracy, memory and time (bench/README.md). Neither form can shrink b
// across a step edge: a linear fit's weighted error there does not change with b.
//
// Stability: steps are taken on log b (so b > 0), clipped per sample, b is clamped to
// [b_min, b_max], and nothing moves until the model has min_samples updates.

#include <algorithm>
#include <cmath>

#include "lib/illum/local_model.h"

namespace relume::illum {

struct BandwidthParams {
  bool adaptive = true;  // false: the paper's constant-bandwidth ablation
  // Chosen on bench/bandwidth_bench's Fig. 6 plane, not on a reference room (bench/README.md):
  // faster rates let the gradient's noise, and its scale-free pull at a step edge, widen b.
  double learning_rate = 1.0;
  double error_floor = 1e-8;        // radiance^2; E below it counts as this
  bool normalize_by_error = false;  // true: divide the step by E (rate independent of units)
  double max_log_step = 0.05;       // per sample, in log b
  // Eq. 8 penalty on small b, in m^4: the paper's 1e-10 read in cm^4. Read in m^4 it is 0.04 at
  // b = 1 cm, many times the data term of an indoor scene, and every bandwidth grows and blurs
  // (bench/README.md). At b_min (0.1 mm) it still pushes up.
  double gamma2 = 1e-18;
  double b_min = 1e-4;  // m
  double b_max = 0.09;  // m; its weight-eps reach (2.15 b) stays inside the 0.2 m search radius
  uint64_t min_samples = 20;
};

// exp(s) for |s| <= 0.1, to s^6 (truncation below 2e-11) in Estrin's scheme. A template, so
// that ReplayModels evaluates it on a vector of lanes with the same arithmetic.
template <class T>
[[gnu::always_inline]] inline T BandwidthGrowthSeries(T s) {
  const T s2 = s * s, s4 = s2 * s2;
  return ((1 + s) + s2 * (1.0 / 2 + s * (1.0 / 6))) +
         s4 * ((1.0 / 24 + s * (1.0 / 120)) + s2 * (1.0 / 720));
}

// Updates the traces with one sample (weight w, |xbar|^2, squared error summed over channels)
// and steps b. Returns the new b. Inline, as RlsUpdate is: it runs once per pair.
inline double UpdateBandwidth(LocalModel* m, double w, double xbar_sq, double e_sq, double lambda,
                              const BandwidthParams& p) {
  BandwidthTraces& t = m->traces;
  if (!(w > 0) || !std::isfinite(e_sq) || !std::isfinite(xbar_sq)) return m->b;
  const double W = lambda * t.W + w;
  const double E_before = t.E;
  t.W = static_cast<float>(W);
  t.E = static_cast<float>(E_before + (w / W) * (e_sq - E_before));
  ++t.n;
  if (!p.adaptive || t.n < p.min_samples) return m->b;
  const double b = m->b;
  const double b2 = b * b;
  // The sample's share (w / W) of dJ/dlog b, divided by the error level E: a positive rescaling,
  // so the minimiser of Eq. 8 is unchanged while the step no longer depends on the radiance scale.
  const double E = p.normalize_by_error ? std::max(E_before, p.error_floor) : 1.0;
  const double inv_b2 = 1 / b2;
  const double g =
      (w / W) * (xbar_sq * inv_b2 * (e_sq - E_before) - 4.0 * p.gamma2 * inv_b2 * inv_b2) / E;
  if (!std::isfinite(g)) return m->b;
  const double step = std::clamp(-p.learning_rate * g, -p.max_log_step, p.max_log_step);
  // Stored in float: round inwards, so that b_min <= b <= b_max holds for the stored value too.
  // exp(step) by its series where the step is small (it is clipped to max_log_step, 0.05 by
  // default): every update takes a step.
  const double growth = std::abs(step) <= 0.1 ? BandwidthGrowthSeries(step) : std::exp(step);
  float bf = static_cast<float>(std::clamp(b * growth, p.b_min, p.b_max));
  if (bf < p.b_min) bf = std::nextafter(bf, INFINITY);
  if (bf > p.b_max) bf = std::nextafter(bf, -INFINITY);
  m->b = bf;
  return m->b;
}

}  // namespace relume::illum
