#pragma once
// Storage is compact (144 bytes): what is kept per model is what bounds a room's memory.
// A local linear model of Lambertian outgoing radiance (paper Sec. IV, method.md section 2), fitted
// in its own tangent frame.
//
//   xbar = first two components of R_c (x - x_c)       (tangent-plane coordinates, metres)
//   xtilde = [1, xbar]
//   yhat_c(x) = beta_c^T xtilde                         (Eq. 2)
//   w_c(x) = exp(-|xbar|^2 / (2 b_c^2))                 (Eq. 3/5)
//
// Our choice (method.md asks for it): the paper's weight ignores the normal, so alone it would
// blend two walls meeting at a corner. The weight is gated to 0 when the sample's normal is more
// than WeightGate::max_normal_angle_deg from N_c, or when the sample lies farther than
// plane_distance_bandwidths * b_c off the model's tangent plane.

#include <cmath>
#include <cstdint>

#include <Eigen/Core>

#include "lib/illum/rls.h"
#include "lib/illum/weight_exp.h"

namespace relume::illum {

struct WeightGate {
  double max_normal_angle_deg = 30.0;
  double plane_distance_bandwidths = 0.5;
};

struct BandwidthTraces {
  float W = 0;     // decayed sum of weights
  float E = 0;     // decayed weighted mean of squared a-priori errors (all channels)
  uint32_t n = 0;  // samples that updated the model
};

// A source clips nearly every sample it gives; a surface lit up to the top code clips a share that
// its noise sets, about half at the top code itself. Measured on the sim scene hidden_lamp, whose
// ceiling is lit up to the top code: at one half its models read as a 10 m2 emitter in 13 of the
// run's 16 emitter fits, at 0.9 in one (the second, from a few samples a model).
inline constexpr double kSaturatedClippedShare = 0.9;

struct LocalModel {
  Eigen::Vector3d x_c =
      Eigen::Vector3d::Zero();  // centre, world (double: rooms far from the origin)
  Eigen::Vector3f N_c = Eigen::Vector3f::UnitZ();  // unit normal
  Eigen::Vector3f t_u = Eigen::Vector3f::UnitX();  // row 0 of R_c; row 1 is t_v()
  float b = 0.01f;                                 // bandwidth, metres
  PackedRls rls;  // unpacked for updates (illumination_learner.cpp)
  BandwidthTraces traces;
  uint32_t saturated_samples = 0;  // clipped ones among its updates since the last reset
  uint16_t surprises = 0;          // consecutive large a-priori errors (change detection)
  uint16_t resets = 0;
  float inserted_radius = 0;  // support radius the index knows this model by

  // Row 1 of R_c, N_c x t_u: derived, not stored, since every model's frame is right-handed.
  // Written out in float, so that every caller (the lockstep replay and the tile query among
  // them) gets the same bits.
  Eigen::Vector3f t_v() const {
    return {N_c[1] * t_u[2] - N_c[2] * t_u[1], N_c[2] * t_u[0] - N_c[0] * t_u[2],
            N_c[0] * t_u[1] - N_c[1] * t_u[0]};
  }
  Eigen::Vector2d Tangent(const Eigen::Vector3d& x) const {
    const Eigen::Vector3d d = x - x_c;
    return {t_u.cast<double>().dot(d), t_v().cast<double>().dot(d)};
  }
  double PlaneDistance(const Eigen::Vector3d& x) const { return N_c.cast<double>().dot(x - x_c); }
  // Gated weight of a sample at x with normal n; *xbar (if given) gets its tangent coordinates
  // when the weight is not gated to 0. Written out in double, left to right, with
  // ExpNonPositive: ReplayModels (model_replay.h) repeats this arithmetic for many models at
  // once, one per vector lane, and is tested to agree to the bit.
  double Weight(const Eigen::Vector3d& x, const Eigen::Vector3f& n, const WeightGate& gate,
                double cos_max_angle, Eigen::Vector2d* xbar = nullptr) const {
    const double nd = double{N_c[0]} * n[0] + double{N_c[1]} * n[1] + double{N_c[2]} * n[2];
    if (nd < cos_max_angle) return 0.0;
    const double d0 = x[0] - x_c[0], d1 = x[1] - x_c[1], d2 = x[2] - x_c[2];
    const double pd = double{N_c[0]} * d0 + double{N_c[1]} * d1 + double{N_c[2]} * d2;
    if (std::abs(pd) > gate.plane_distance_bandwidths * b) return 0.0;
    const double u = double{t_u[0]} * d0 + double{t_u[1]} * d1 + double{t_u[2]} * d2;
    const Eigen::Vector3f tv = t_v();
    const double v = double{tv[0]} * d0 + double{tv[1]} * d1 + double{tv[2]} * d2;
    if (xbar) *xbar = {u, v};
    const double bd = b;
    return ExpNonPositive(-(u * u + v * v) / (2 * bd * bd));
  }
  Eigen::Vector3d Predict(const Eigen::Vector2d& xbar) const {
    return rls.Predict(Eigen::Vector3d(1.0, xbar.x(), xbar.y()));
  }
  Eigen::Vector3d Intercept() const { return rls.beta.row(0).transpose().cast<double>(); }
  // The channels (bit c) whose intercept only bounds the light from below: those above tau_max,
  // and all three where at least kSaturatedClippedShare of the samples that updated the model
  // since its last reset were clipped. The second rule finds a source under a photometric gain
  // above 1 (auto exposure), which divides its clipped samples below tau_max: so divided, the
  // default scene's lamp had no model above tau_max, of 178,384 clipped samples, and no emitter
  // was found. All three, because a sample's flag does not say which channel clipped, and a white
  // balance that drifts divides each by a gain of its own: tested against the brightest channel
  // instead (within tau_max of it), wb_drift 0.1 left the lamp's red and green measured, at 0.58
  // and 0.64.
  uint8_t SaturatedChannels(double tau_max) const {
    if (traces.n > 0 && saturated_samples >= kSaturatedClippedShare * traces.n) return 0b111;
    const Eigen::Vector3d c = Intercept();
    return static_cast<uint8_t>((c[0] > tau_max) | (c[1] > tau_max) << 1 | (c[2] > tau_max) << 2);
  }
  bool Saturated(double tau_max) const { return SaturatedChannels(tau_max) != 0; }
};

// A model at sample (x, n): R_c maps N_c to +z; its first two rows span the tangent plane.
LocalModel MakeModel(const Eigen::Vector3d& x, const Eigen::Vector3f& n, double b,
                     const RlsParams& rls);

}  // namespace relume::illum
