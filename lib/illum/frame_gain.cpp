#include "lib/illum/frame_gain.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include <tbb/parallel_for.h>

#include "lib/core/param_error.h"
#include "lib/core/sample_flags.h"
#include "lib/core/stats.h"

namespace relume::illum {

void Validate(const FrameGainParams& p) {
  if (p.max_samples < 1) throw core::ParamError("max_samples", "must be >= 1");
  if (p.min_samples < 1) throw core::ParamError("min_samples", "must be >= 1");
  if (p.run_samples < 1) throw core::ParamError("run_samples", "must be >= 1");
  if (!(p.min_radiance >= 0) || !std::isfinite(p.min_radiance)) {
    throw core::ParamError("min_radiance", "must be finite and >= 0");
  }
  if (!(p.max_radiance > 0 && p.max_radiance <= 1)) {
    throw core::ParamError("max_radiance", "must be in (0, 1]");
  }
  if (!(p.clip_sigmas > 0) || !std::isfinite(p.clip_sigmas)) {
    throw core::ParamError("clip_sigmas", "must be finite and > 0");
  }
  if (!(p.max_gain > 1) || !std::isfinite(p.max_gain)) {
    throw core::ParamError("max_gain", "must be finite and > 1");
  }
  if (!(p.min_step >= 0 && p.min_step < 1)) throw core::ParamError("min_step", "must be in [0, 1)");
  if (!(p.activation_step >= 0 && p.activation_step < 1)) {
    throw core::ParamError("activation_step", "must be in [0, 1)");
  }
}

namespace {

// Median of v (reordered).
double Median(std::vector<double>* v) {
  const size_t mid = v->size() / 2;
  std::nth_element(v->begin(), v->begin() + mid, v->end());
  return (*v)[mid];
}

}  // namespace

FrameGain EstimateFrameGain(const IlluminationField& field, const SampleBatch& batch,
                            double saturation_level, const FrameGainParams& p,
                            const Eigen::Vector3d& expected_gain) {
  FrameGain g;
  if (!(saturation_level > 0) || !std::isfinite(saturation_level)) return g;
  const double lo = p.min_radiance, hi = p.max_radiance * saturation_level;
  const float tau = static_cast<float>(p.tau_max * saturation_level);
  // Runs of run_samples consecutive usable samples (neighbouring pixels, which share their
  // cells and models), the runs spread evenly over the frame: spread one by one, every query
  // missed every cache. Where whole stretches of the frame are unusable (saturated, rejected)
  // the usable ones give longer runs, up to about max_samples in all.
  const size_t run = static_cast<size_t>(std::max(1, p.run_samples));
  const size_t max_n = static_cast<size_t>(p.max_samples);
  const size_t runs = std::max<size_t>(1, max_n / run);
  const size_t stride = std::max<size_t>(1, batch.count / runs);
  std::vector<uint32_t> usable;
  auto select = [&](size_t quota) {
    usable.clear();
    for (size_t start = 0; start < batch.count; start += stride) {
      size_t taken = 0;
      for (size_t i = start; i < std::min(batch.count, start + stride) && taken < quota; ++i) {
        const uint8_t f = batch.flags ? batch.flags[i] : 0;
        if ((f & (core::kSampleRejectMask | core::kSampleSaturated)) != 0) continue;
        if (!batch.position_world[i].allFinite() || !batch.normal_world[i].allFinite()) continue;
        if (!batch.radiance[i].allFinite()) continue;
        usable.push_back(static_cast<uint32_t>(i));
        ++taken;
      }
    }
  };
  select(run);
  if (!usable.empty() && usable.size() < max_n / 2) select(run * (max_n / usable.size() + 1));
  const size_t n = usable.size();
  if (n < static_cast<size_t>(p.min_samples)) return g;
  std::vector<Eigen::Vector3d> y(n), L(n);
  std::vector<uint8_t> ok(n, 0);
  tbb::parallel_for(tbb::blocked_range<size_t>(0, n, 256), [&](const auto& range) {
    for (size_t k = range.begin(); k != range.end(); ++k) {
      const uint32_t i = usable[k];
      // Eq. 4 over the models that never learned a clipped sample. A saturated model's intercept
      // is a lower bound, and a model that learned clipped samples sits at the edge of a source,
      // where the radiance changes fastest and a pixel mixes the source with its surround: on
      // room_c's fixed exposure, blends with such a model read 0.91 of the measurement on
      // average and the others 1.00, and being the brightest they steered the ratio of sums.
      const Eigen::Vector3d x = batch.position_world[i].cast<double>();
      Eigen::Vector3d a = Eigen::Vector3d::Zero();
      bool clipped = false;
      const double W =
          field.ForEachModelAt(x, batch.normal_world[i], [&](const LocalModel& m, double w) {
            clipped |= m.saturated_samples > 0 || m.Intercept().maxCoeff() > tau;
            a += w * m.Predict(m.Tangent(x));
          });
      if (!(W > 0) || clipped) continue;
      const Eigen::Vector3f Lk = (a / W).cast<float>();
      // Chosen by the prediction alone, in the camera's units at the expected gain: choosing by
      // the measurement would cut off one side of its noise (the dark side at min_radiance, the
      // bright one at max_radiance) and bias the ratio, and so would a prediction in the field's
      // units where the camera's gain is above 1: the clipped samples it lets in are left out.
      const Eigen::Vector3f expected = expected_gain.cast<float>().cwiseProduct(Lk);
      if (!(Lk.allFinite() && expected.minCoeff() > lo && expected.maxCoeff() < hi)) continue;
      y[k] = batch.radiance[i].cast<double>();
      L[k] = Lk.cast<double>();
      ok[k] = 1;
    }
  });
  std::vector<Eigen::Vector3d> ratios, measured, predicted;
  ratios.reserve(n);
  for (size_t k = 0; k < n; ++k) {
    if (!ok[k]) continue;
    ratios.push_back(y[k].cwiseQuotient(L[k]));
    measured.push_back(y[k]);
    predicted.push_back(L[k]);
  }
  g.compared = ratios.size();
  if (g.compared < static_cast<size_t>(p.min_samples)) return g;

  Eigen::Vector3d centre, sigma;
  std::vector<double> c(ratios.size());
  for (int ch = 0; ch < 3; ++ch) {
    for (size_t k = 0; k < ratios.size(); ++k) c[k] = ratios[k][ch];
    centre[ch] = Median(&c);
    for (size_t k = 0; k < ratios.size(); ++k) c[k] = std::abs(ratios[k][ch] - centre[ch]);
    // 1.4826 MAD: the standard deviation of normal data. The floor keeps a noiseless synthetic
    // frame (every ratio equal) from clipping all but the exact median.
    sigma[ch] = std::max(1.4826 * Median(&c), 1e-3 * std::abs(centre[ch]));
  }
  // Over the samples that are inliers in every channel (one off in a channel is a wrong
  // correspondence, and wrong in the others too), the ratio of the sums: unbiased for noise of
  // any shape (a median or a mean of logs is not, for the skewed noise of dark pixels or of a
  // path tracer, and a learner that divides every frame by a biased gain integrates the bias,
  // frame after frame, into the scale of the whole field).
  Eigen::Vector3d sum_y = Eigen::Vector3d::Zero(), sum_L = Eigen::Vector3d::Zero();
  Eigen::Vector3d sum_sq = Eigen::Vector3d::Zero();
  for (size_t k = 0; k < ratios.size(); ++k) {
    const Eigen::Vector3d d = ratios[k] - centre;
    if ((d.array().abs() > p.clip_sigmas * sigma.array()).any()) continue;
    sum_y += measured[k];
    sum_L += predicted[k];
    sum_sq += d.cwiseProduct(d);
    ++g.kept;
  }
  if (g.kept < static_cast<size_t>(p.min_samples)) return g;
  const Eigen::Vector3d gain = sum_y.cwiseQuotient(sum_L);
  if (!gain.allFinite() || gain.minCoeff() <= 0) return g;
  const double log_max = std::log(p.max_gain);
  if ((gain.array().log().abs() > log_max).any()) return g;
  g.gain = gain;
  g.sigma = (sum_sq / static_cast<double>(g.kept)).cwiseSqrt();
  g.estimated = true;
  return g;
}

FrameGainTracker::FrameGainTracker(const FrameGainParams& p) : p_(p) {
  Validate(p);
}

FrameGain FrameGainTracker::Next(const IlluminationField* field, const SampleBatch& batch,
                                 double saturation_level) {
  FrameGain g;
  if (field) g = EstimateFrameGain(*field, batch, saturation_level, p_, gain_);
  auto beyond = [&](const Eigen::Vector3d& a, const Eigen::Vector3d& b, double step) {
    return ((a.cwiseQuotient(b) - Eigen::Vector3d::Ones()).cwiseAbs().array() > step).any();
  };
  if (g.estimated && !active_)
    active_ = beyond(g.gain, Eigen::Vector3d::Ones(), p_.activation_step);
  const bool moved = active_ && g.estimated && beyond(g.gain, gain_, p_.min_step);
  if (moved) {
    gain_ = g.gain;
  } else {
    g.gain = gain_;
  }
  return g;
}

void ApplyFrameGain(const FrameGain& g, const SampleBatch& batch, Eigen::Vector3f* radiance_out) {
  const Eigen::Array3f inv = g.gain.cwiseInverse().cast<float>().array();
  for (size_t i = 0; i < batch.count; ++i) {
    radiance_out[i] = (batch.radiance[i].array() * inv).matrix();
  }
}

}  // namespace relume::illum
