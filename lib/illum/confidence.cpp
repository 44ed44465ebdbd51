#include "lib/illum/confidence.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

namespace relume::illum {

double ModelConfidence(const LocalModel& m, const ConfidenceParams& p) {
  const double n = m.traces.n;
  const double count = n / (n + p.samples_half);
  const double E = m.traces.E, P00 = m.rls.P[0];
  const double level = m.rls.beta.row(0).cwiseAbs().mean() + p.radiance_floor;
  if (!std::isfinite(E) || !std::isfinite(P00) || !std::isfinite(level)) return 0.0;
  // E sums the three channels' squared errors.
  const double r = std::sqrt(std::max(0.0, E / 3) * std::max(0.0, P00)) / level;
  const double c = count * p.relative_error_half / (p.relative_error_half + r);
  return std::isfinite(c) ? std::clamp(c, 0.0, 1.0) : 0.0;
}

void ConfidenceBatch(const IlluminationField& field, const Eigen::Vector3f* x,
                     const Eigen::Vector3f* n, size_t count, float* out,
                     const ConfidenceParams& p) {
  if (count > field.models() / 16) field.PrepareForQueries();
  tbb::parallel_for(tbb::blocked_range<size_t>(0, count, 1024), [&](const auto& r) {
    for (size_t i = r.begin(); i != r.end(); ++i) {
      if (!x[i].allFinite() || !n[i].allFinite()) {
        out[i] = std::numeric_limits<float>::quiet_NaN();
        continue;
      }
      double acc = 0;
      const double W = field.ForEachModelAt(
          x[i].cast<double>(), n[i],
          [&](const LocalModel& m, double w) { acc += w * ModelConfidence(m, p); });
      out[i] = W > 0 ? static_cast<float>(acc / W * std::min(1.0, W / p.full_weight)) : 0.0f;
    }
  });
}

void EstimateAndConfidenceBatch(const IlluminationField& field, const Eigen::Vector3f* x,
                                const Eigen::Vector3f* n, size_t count, Eigen::Vector3f* L,
                                float* conf, const ConfidenceParams& p) {
  if (count > field.models() / 16) field.PrepareForQueries();
  constexpr float kNan = std::numeric_limits<float>::quiet_NaN();
  tbb::parallel_for(tbb::blocked_range<size_t>(0, count, 1024), [&](const auto& r) {
    for (size_t i = r.begin(); i != r.end(); ++i) {
      L[i].setConstant(kNan);
      if (!x[i].allFinite() || !n[i].allFinite()) {
        conf[i] = kNan;
        continue;
      }
      const Eigen::Vector3d xd = x[i].cast<double>();
      double c = 0;
      Eigen::Vector3d y = Eigen::Vector3d::Zero();
      const double W = field.ForEachModelAt(xd, n[i], [&](const LocalModel& m, double w) {
        c += w * ModelConfidence(m, p);
        y += w * m.Predict(m.Tangent(xd));
      });
      conf[i] = W > 0 ? static_cast<float>(c / W * std::min(1.0, W / p.full_weight)) : 0.0f;
      if (W > 0 && (y / W).allFinite()) L[i] = (y / W).cast<float>();
    }
  });
}

}  // namespace relume::illum
