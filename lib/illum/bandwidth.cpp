#include "lib/illum/bandwidth.h"

#include <algorithm>
#include <cmath>

namespace relume::illum {

double UpdateBandwidth(LocalModel* m, double w, double xbar_sq, double e_sq, double lambda,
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
  // default; truncation below 2e-11 there): every update takes a step.
  const double growth =
      std::abs(step) <= 0.1
          ? 1 + step * (1 + step * (1.0 / 2 +
                                    step * (1.0 / 6 +
                                            step * (1.0 / 24 + step * (1.0 / 120 + step / 720)))))
          : std::exp(step);
  float bf = static_cast<float>(std::clamp(b * growth, p.b_min, p.b_max));
  if (bf < p.b_min) bf = std::nextafter(bf, INFINITY);
  if (bf > p.b_max) bf = std::nextafter(bf, -INFINITY);
  m->b = bf;
  return m->b;
}

}  // namespace relume::illum
