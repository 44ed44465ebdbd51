#include "lib/illum/model_replay.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <stdexcept>
#include <string>

#include "lib/core/sample_flags.h"
#include "lib/illum/lane_pack.h"

namespace relume::illum {

uint32_t ReplayStride(uint32_t n) {
  if (n < 3) return 1;
  uint32_t s = static_cast<uint32_t>(n * 0.6180339887498949);
  while (s > 1 && std::gcd(s, n) != 1) --s;
  return std::max<uint32_t>(s, 1);
}

namespace {

// Huber's weight for an a-priori error beyond sqrt(k2) RMS error levels: w sqrt(k2 level / e_sq),
// never below what RlsUpdate still takes, so that an outlier is always counted by the change
// detection.
double RobustWeight(double w, double e_sq, double level, double k2, const RlsParams& rp) {
  return std::max(w * std::sqrt(k2 * level / e_sq), rp.min_weight);
}

using lanes::Any;
using lanes::Finite;
using lanes::RoundToFloat;
using lanes::SelectLanes;

// The lanes' state, one LanePack per quantity. P is stored as its six distinct entries
// (00, 01, 02, 11, 12, 22); beta(r, c) as B[3 r + c] (r: intercept, slope u, slope v; c:
// channel). Counters are int64 lanes that wrap as the record's fields do.
template <class V, int G>
struct Lanes {
  using D = lanes::LanePack<V, G>;
  using M = lanes::LaneMask<V, G>;
  static constexpr int kLanes = D::kLanes;
  D x_c[3], N_c[3], t_u[3], t_v[3];  // the models' frames
  D P[6], B[9], lambda, b, W, E;     // what the replay changes
  M updates, n, surprises, resets, saturated;
  LocalModel* m[kLanes];
  uint32_t k[kLanes], count[kLanes], stride[kLanes], j[kLanes], r[kLanes];
  bool active[kLanes];

  RELUME_LANES_INLINE void Load(int l, LocalModel* model, size_t list_index, uint32_t n_samples,
                                bool golden) {
    const PackedRls& s = model->rls;
    for (int q = 0; q < 6; ++q) P[q].Set(l, s.P[q]);
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) B[3 * r + c].Set(l, s.beta(r, c));
    }
    const Eigen::Vector3f tv = model->t_v();
    for (int a = 0; a < 3; ++a) {
      x_c[a].Set(l, model->x_c[a]);
      N_c[a].Set(l, model->N_c[a]);
      t_u[a].Set(l, model->t_u[a]);
      t_v[a].Set(l, tv[a]);
    }
    lambda.Set(l, s.lambda);
    updates.Set(l, s.updates);
    b.Set(l, model->b);
    W.Set(l, model->traces.W);
    E.Set(l, model->traces.E);
    n.Set(l, model->traces.n);
    surprises.Set(l, model->surprises);
    resets.Set(l, model->resets);
    saturated.Set(l, model->saturated_samples);
    m[l] = model;
    k[l] = static_cast<uint32_t>(list_index);
    count[l] = n_samples;
    stride[l] = golden ? ReplayStride(n_samples) : 1;
    j[l] = 0;
    r[l] = 0;
    active[l] = true;
  }

  // Rounds as PackedRls::Pack and the record's float fields do.
  RELUME_LANES_INLINE void Store(int l) const {
    PackedRls& s = m[l]->rls;
    for (int q = 0; q < 6; ++q) s.P[q] = static_cast<float>(P[q][l]);
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) s.beta(r, c) = static_cast<float>(B[3 * r + c][l]);
    }
    s.lambda = static_cast<float>(lambda[l]);
    s.updates = static_cast<uint32_t>(std::min<uint64_t>(updates[l], 0xffffffffu));
    LocalModel& model = *m[l];
    model.b = static_cast<float>(b[l]);
    model.traces.W = static_cast<float>(W[l]);
    model.traces.E = static_cast<float>(E[l]);
    model.traces.n = static_cast<uint32_t>(n[l]);
    model.surprises = static_cast<uint16_t>(surprises[l]);
    model.resets = static_cast<uint16_t>(resets[l]);
    model.saturated_samples = static_cast<uint32_t>(saturated[l]);
  }
};

// The float nearest to x from above (below): where UpdateBandwidth's nextafter lands when the
// rounded bandwidth falls outside [b_min, b_max].
double FloatAtLeast(double x) {
  float f = static_cast<float>(x);
  if (f < x) f = std::nextafter(f, INFINITY);
  return f;
}
double FloatAtMost(double x) {
  float f = static_cast<float>(x);
  if (f > x) f = std::nextafter(f, -INFINITY);
  return f;
}

template <class V, int G>
RELUME_LANES_INLINE void ReplayKernel(const ReplayParams& p, const ReplaySamples& s,
                                      LocalModel* const* models, const uint32_t* list,
                                      const uint32_t* offset, size_t begin, size_t end) {
  using L_t = Lanes<V, G>;
  using D = typename L_t::D;
  using M = typename L_t::M;
  constexpr int kLanes = L_t::kLanes;
  L_t L{};
  // Lanes that never hold a model hold a benign one: their arithmetic stays finite.
  for (int q : {0, 3, 5}) L.P[q] = D::Splat(1);
  L.lambda = L.b = D::Splat(1);
  L.N_c[2] = L.t_u[0] = L.t_v[1] = D::Splat(1);
  size_t next = begin;
  auto refill = [&](int l) {
    while (next < end) {
      const size_t k = next++;
      const uint32_t n = offset[k + 1] - offset[k];
      if (n == 0) continue;
      L.Load(l, models[k], k, n, p.golden_stride);
      return;
    }
    L.active[l] = false;
  };
  for (int l = 0; l < kLanes; ++l) refill(l);

  const RlsParams& rp = p.rls;
  const BandwidthParams& bp = p.bandwidth;
  const double tau = rp.lambda_tau, lambda_step = (1 - rp.lambda_tau) * rp.lambda_final;
  const double b_min_f = FloatAtLeast(bp.b_min), b_max_f = FloatAtMost(bp.b_max);
  const M all = M::Splat(-1), none = M::Splat(0);
  const M change_on = p.change_ratio > 0 ? all : none;
  const M adaptive = bp.adaptive ? all : none;
  const D zero = D::Splat(0), one = D::Splat(1);
  const int64_t min_samples = static_cast<int64_t>(std::min<uint64_t>(bp.min_samples, INT64_MAX));
  const double robust_k2 = p.robust_k * p.robust_k;
  // This step's sample per lane; idle lanes keep their last one, finite and masked out.
  D x[3] = {zero, zero, zero}, nrm[3] = {zero, zero, one}, y[3] = {zero, zero, zero};
  M active = none, sat_flag = none;
  D sw = one;  // the samples' weights (ReplaySamples::weight)

  for (;;) {
    bool any = false;
    for (int l = 0; l < kLanes; ++l) {
      if (!L.active[l]) {
        active.Set(l, 0);
        continue;
      }
      any = true;
      active.Set(l, -1);
      const uint32_t i = list[offset[L.k[l]] + L.r[l]];
      L.r[l] = L.r[l] + L.stride[l] >= L.count[l] ? L.r[l] + L.stride[l] - L.count[l]
                                                  : L.r[l] + L.stride[l];
      {
        // The lane's next sample, a step ahead: the stride jumps through the model's list.
        const uint32_t i_next = list[offset[L.k[l]] + L.r[l]];
        __builtin_prefetch(&s.position_world[i_next]);
        __builtin_prefetch(&s.normal_world[i_next]);
        __builtin_prefetch(&s.radiance[i_next]);
      }
      for (int a = 0; a < 3; ++a) {
        x[a].Set(l, s.position_world[i][a]);
        nrm[a].Set(l, s.normal_world[i][a]);
        y[a].Set(l, s.radiance[i][a]);
      }
      sat_flag.Set(l, s.flags && (s.flags[i] & core::kSampleSaturated) ? -1 : 0);
      if (s.weight) sw.Set(l, s.weight[i]);
    }
    if (!any) break;

    // The gated weight, LocalModel::Weight's arithmetic.
    const D nd = L.N_c[0] * nrm[0] + L.N_c[1] * nrm[1] + L.N_c[2] * nrm[2];
    const D d0 = x[0] - L.x_c[0], d1 = x[1] - L.x_c[1], d2 = x[2] - L.x_c[2];
    const D pd = L.N_c[0] * d0 + L.N_c[1] * d1 + L.N_c[2] * d2;
    const D pd_max = p.gate.plane_distance_bandwidths * L.b;
    const M gated = (nd < p.cos_gate) | (pd > pd_max) | (pd < -pd_max);
    D u = L.t_u[0] * d0 + L.t_u[1] * d1 + L.t_u[2] * d2;
    D v = L.t_v[0] * d0 + L.t_v[1] * d1 + L.t_v[2] * d2;
    D w = SelectLanes(gated, zero, ExpNonPositive(-(u * u + v * v) / (2 * L.b * L.b)));
    if (s.weight) w = w * sw;
    // RlsUpdate's refusals: a negligible weight, non-finite input. Refused lanes compute on
    // inert values, and keep their state.
    M ok = active & (w >= rp.min_weight) & Finite(w) & Finite(u) & Finite(v) & Finite(y[0]) &
           Finite(y[1]) & Finite(y[2]);
    w = SelectLanes(ok, w, one);
    u = SelectLanes(ok, u, zero);
    v = SelectLanes(ok, v, zero);
    D yc[3];
    for (int c = 0; c < 3; ++c) yc[c] = SelectLanes(ok, y[c], zero);
    // The a-priori error, RlsUpdate's arithmetic.
    D e[3];
    for (int c = 0; c < 3; ++c) e[c] = yc[c] - (L.B[c] + L.B[3 + c] * u + L.B[6 + c] * v);
    const D e_sq = e[0] * e[0] + e[1] * e[1] + e[2] * e[2];
    const D E_level = SelectLanes(L.E < bp.error_floor, D::Splat(bp.error_floor), L.E);

    // The weight the estimator takes (RobustWeight's arithmetic): outliers are rare, so the
    // square root runs lane by lane.
    D w_fit = w;
    if (robust_k2 > 0) {
      const M outlier = ok & (L.n >= min_samples) & (e_sq > robust_k2 * E_level);
      if (Any(outlier)) {
        for (int l = 0; l < kLanes; ++l) {
          if (outlier[l]) w_fit.Set(l, RobustWeight(w[l], e_sq[l], E_level[l], robust_k2, rp));
        }
      }
    }

    // Weighted RLS (Eq. 6-7), RlsUpdate's arithmetic.
    D lam = L.lambda;
    if (rp.weighted_forgetting) {
      lam = SelectLanes(ok, ForgettingSeries(L.lambda, w_fit), L.lambda);
      const D dl = 1 - L.lambda;
      const M other = ok & ~((dl >= 0.0) & (dl <= 0.05) & (w_fit > 0.0) & (w_fit <= 1.0));
      if (Any(other)) {
        for (int l = 0; l < kLanes; ++l) {
          if (other[l]) lam.Set(l, std::exp(w_fit[l] * std::log(L.lambda[l])));
        }
      }
    }
    const D px0 = L.P[0] + L.P[1] * u + L.P[2] * v;
    const D px1 = L.P[1] + L.P[3] * u + L.P[4] * v;
    const D px2 = L.P[2] + L.P[4] * u + L.P[5] * v;
    const D denom = lam / w_fit + (px0 + u * px1 + v * px2);
    ok &= (denom > 0.0) & Finite(denom);
    const D inv_denom = 1 / denom;
    const D K[3] = {px0 * inv_denom, px1 * inv_denom, px2 * inv_denom};
    const D il = 1 / lam;
    D Pn[6] = {(L.P[0] - K[0] * px0) * il, (L.P[1] - K[0] * px1) * il, (L.P[2] - K[0] * px2) * il,
               (L.P[3] - K[1] * px1) * il, (L.P[4] - K[1] * px2) * il, (L.P[5] - K[2] * px2) * il};
    // The eigen-solve runs only when the bounds may be violated (RlsUpdate's test).
    D smallest = Pn[0];
    smallest = SelectLanes(Pn[3] < smallest, Pn[3], smallest);
    smallest = SelectLanes(Pn[5] < smallest, Pn[5], smallest);
    const M clamp =
        ok & (MayExceed(Pn[0], Pn[1], Pn[2], Pn[3], Pn[4], Pn[5], rp.p_max) | ~(smallest > 0.0));
    if (Any(clamp)) {
      for (int l = 0; l < kLanes; ++l) {
        if (!clamp[l]) continue;
        Eigen::Matrix3d Pl;
        Pl << Pn[0][l], Pn[1][l], Pn[2][l], Pn[1][l], Pn[3][l], Pn[4][l], Pn[2][l], Pn[4][l],
            Pn[5][l];
        ClampCovariance(&Pl, rp.p_max);
        const int idx[6][2] = {{0, 0}, {0, 1}, {0, 2}, {1, 1}, {1, 2}, {2, 2}};
        for (int q = 0; q < 6; ++q) Pn[q].Set(l, Pl(idx[q][0], idx[q][1]));
      }
    }
    for (int q = 0; q < 6; ++q) ok &= Finite(Pn[q]);
    for (int q = 0; q < 6; ++q) L.P[q] = SelectLanes(ok, Pn[q], L.P[q]);
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) {
        L.B[3 * r + c] = SelectLanes(ok, L.B[3 * r + c] + K[r] * e[c], L.B[3 * r + c]);
      }
    }
    L.lambda = SelectLanes(ok, tau * L.lambda + lambda_step, L.lambda);
    L.updates = L.updates - ok;

    // Change detection, then UpdateBandwidth's arithmetic. A surprise is an a-priori error far
    // above the model's error level: not noise the model knows, so it moves neither b nor the
    // level it is judged against (else the level would catch up within a dozen samples, before
    // a run could complete, and the large errors of a light change would read as detail and
    // shrink b).
    const M surprise = ok & change_on & (L.n >= min_samples) & (e_sq > p.change_ratio * E_level);
    const M heavy = ok & (w > 0.5);
    const M counted = surprise & heavy;
    L.surprises = SelectLanes(counted, (L.surprises + 1) & 0xffff,
                              SelectLanes(heavy & ~surprise, none, L.surprises));
    const M reset = counted & (L.surprises >= static_cast<int64_t>(p.change_run));
    if (Any(reset)) {
      // The light here changed: covariance resetting. A forgetting factor alone would keep a
      // fixed share of the old evidence (prod lambda_k converges), so the estimate would stall
      // short of the new value.
      for (int q = 0; q < 6; ++q) {
        L.P[q] =
            SelectLanes(reset, D::Splat((q == 0 || q == 3 || q == 5) ? rp.p_initial : 0), L.P[q]);
      }
      L.lambda = SelectLanes(reset, D::Splat(rp.lambda_initial), L.lambda);
      L.W = SelectLanes(reset, zero, L.W);
      L.E = SelectLanes(reset, zero, L.E);
      L.n = SelectLanes(reset, none, L.n);
      L.saturated = SelectLanes(reset, none, L.saturated);
      L.surprises = SelectLanes(reset, none, L.surprises);
      L.resets = SelectLanes(reset, (L.resets + 1) & 0xffff, L.resets);
    }
    const D xbar_sq = u * u + v * v;
    const M traced = ok & ~surprise & (w > 0.0) & Finite(e_sq) & Finite(xbar_sq);
    const D W = lam * L.W + w;
    const D E_before = L.E;
    const D w_share = w / W;
    L.W = SelectLanes(traced, RoundToFloat(W), L.W);
    L.E = SelectLanes(traced, RoundToFloat(E_before + w_share * (e_sq - E_before)), L.E);
    L.n = SelectLanes(traced, (L.n + 1) & 0xffffffff, L.n);
    const M stepped = traced & adaptive & (L.n >= min_samples);
    if (Any(stepped)) {
      const D b = L.b;
      const D inv_b2 = 1 / (b * b);
      D g = w_share * (xbar_sq * inv_b2 * (e_sq - E_before) - 4.0 * bp.gamma2 * inv_b2 * inv_b2);
      if (bp.normalize_by_error) {
        g = g / SelectLanes(E_before < bp.error_floor, D::Splat(bp.error_floor), E_before);
      }
      const M moves = stepped & Finite(g);
      D step = -bp.learning_rate * g;
      step = SelectLanes(step < -bp.max_log_step, D::Splat(-bp.max_log_step),
                         SelectLanes(step > bp.max_log_step, D::Splat(bp.max_log_step), step));
      D growth = BandwidthGrowthSeries(step);
      const M large = moves & ~((step <= 0.1) & (step >= -0.1));
      if (Any(large)) {
        for (int l = 0; l < kLanes; ++l) {
          if (large[l]) growth.Set(l, std::exp(step[l]));
        }
      }
      const D grown = b * growth;
      D bf = RoundToFloat(SelectLanes(grown < bp.b_min, D::Splat(bp.b_min),
                                      SelectLanes(grown > bp.b_max, D::Splat(bp.b_max), grown)));
      bf = SelectLanes(bf < bp.b_min, D::Splat(b_min_f), bf);
      bf = SelectLanes(bf > bp.b_max, D::Splat(b_max_f), bf);
      L.b = SelectLanes(moves, bf, L.b);
    }
    L.b = SelectLanes(ok, RoundToFloat(SelectLanes(L.b > p.b_cap, D::Splat(p.b_cap), L.b)), L.b);
    L.saturated = SelectLanes(ok & sat_flag, (L.saturated + 1) & 0xffffffff, L.saturated);

    for (int l = 0; l < kLanes; ++l) {
      if (!L.active[l] || ++L.j[l] < L.count[l]) continue;
      L.Store(l);
      refill(l);
    }
  }
}

// The kernel for each instruction set, and its number of vector groups, chosen with
// bench/replay_bench on one Zen 5 core (ns per pair; one-at-a-time reference 68-74):
//   AVX-512 (8 lanes a vector): 1 group 21.9-22.3, 2 groups 20.6-21.3, 3 groups 24.9-25.0
//   AVX2 (4 lanes): 1 group 29.7, 2 groups 23.2-24.7, 3 groups 25.3
//   SSE2 (2 lanes): 1 group 64.9, 2 groups 45.6, 3 groups 41.6-42.3, 4 groups 54.0-56.4
// More groups overlap more update chains, until the registers run out. Elsewhere than x86-64,
// only the 16-byte kernel is built (the compiler maps it to that target's vectors).
#if defined(__x86_64__)
[[gnu::target("avx512f,avx512dq,avx512vl,avx2,avx,bmi2")]] void ReplayAvx512(
    const ReplayParams& p, const ReplaySamples& s, LocalModel* const* models, const uint32_t* list,
    const uint32_t* offset, size_t begin, size_t end) {
  typedef double V __attribute__((vector_size(64)));
  ReplayKernel<V, 2>(p, s, models, list, offset, begin, end);
}
[[gnu::target("avx2,avx")]] void ReplayAvx2(const ReplayParams& p, const ReplaySamples& s,
                                            LocalModel* const* models, const uint32_t* list,
                                            const uint32_t* offset, size_t begin, size_t end) {
  typedef double V __attribute__((vector_size(32)));
  ReplayKernel<V, 2>(p, s, models, list, offset, begin, end);
}
#endif
void ReplaySse2(const ReplayParams& p, const ReplaySamples& s, LocalModel* const* models,
                const uint32_t* list, const uint32_t* offset, size_t begin, size_t end) {
  typedef double V __attribute__((vector_size(16)));
  ReplayKernel<V, 3>(p, s, models, list, offset, begin, end);
}

}  // namespace

bool ReplayIsaSupported(ReplayIsa isa) {
  switch (isa) {
    case ReplayIsa::kSse2:
      return true;
#if defined(__x86_64__)
    case ReplayIsa::kAvx2:
      return __builtin_cpu_supports("avx2");
    case ReplayIsa::kAvx512:
      return __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512dq") &&
             __builtin_cpu_supports("avx512vl");
#else
    default:
      return false;
#endif
  }
  return false;
}

ReplayIsa BestReplayIsa() {
  static const ReplayIsa best = ReplayIsaSupported(ReplayIsa::kAvx512) ? ReplayIsa::kAvx512
                                : ReplayIsaSupported(ReplayIsa::kAvx2) ? ReplayIsa::kAvx2
                                                                       : ReplayIsa::kSse2;
  return best;
}

const char* ReplayIsaName(ReplayIsa isa) {
  switch (isa) {
    case ReplayIsa::kSse2:
      return "sse2";
    case ReplayIsa::kAvx2:
      return "avx2";
    case ReplayIsa::kAvx512:
      return "avx512";
  }
  return "?";
}

void ReplayModels(const ReplayParams& p, const ReplaySamples& s, LocalModel* const* models,
                  const uint32_t* list, const uint32_t* offset, size_t begin, size_t end,
                  ReplayIsa isa) {
  if (!ReplayIsaSupported(isa)) {
    throw std::invalid_argument(std::string("ReplayModels: this CPU lacks ") + ReplayIsaName(isa));
  }
  switch (isa) {
#if defined(__x86_64__)
    case ReplayIsa::kAvx512:
      return ReplayAvx512(p, s, models, list, offset, begin, end);
    case ReplayIsa::kAvx2:
      return ReplayAvx2(p, s, models, list, offset, begin, end);
#endif
    default:
      return ReplaySse2(p, s, models, list, offset, begin, end);
  }
}

void ReplayModelsReference(const ReplayParams& p, const ReplaySamples& s, LocalModel* const* models,
                           const uint32_t* list, const uint32_t* offset, size_t begin, size_t end) {
  const BandwidthParams& bp = p.bandwidth;
  const double robust_k2 = p.robust_k * p.robust_k;
  for (size_t k = begin; k < end; ++k) {
    LocalModel& m = *models[k];
    RlsState rls = m.rls.Unpack();
    const uint32_t n = offset[k + 1] - offset[k];
    const uint32_t stride = p.golden_stride ? ReplayStride(n) : 1;
    for (uint32_t j = 0, r = 0; j < n; ++j, r = r + stride >= n ? r + stride - n : r + stride) {
      const uint32_t i = list[offset[k] + r];
      Eigen::Vector2d xbar = Eigen::Vector2d::Zero();
      double w = m.Weight(s.position_world[i].cast<double>(), s.normal_world[i], p.gate, p.cos_gate,
                          &xbar);
      if (s.weight) w = w * double{s.weight[i]};
      if (w < p.rls.min_weight) continue;
      const Eigen::Vector3d x(1.0, xbar.x(), xbar.y());
      const Eigen::Vector3d y = s.radiance[i].cast<double>();
      double w_fit = w;
      if (robust_k2 > 0 && m.traces.n >= bp.min_samples && x.allFinite() && y.allFinite()) {
        Eigen::Vector3d e;
        for (int c = 0; c < 3; ++c) {
          e[c] = y[c] - (rls.beta(0, c) * x[0] + rls.beta(1, c) * x[1] + rls.beta(2, c) * x[2]);
        }
        const double e_sq = e[0] * e[0] + e[1] * e[1] + e[2] * e[2];
        const double level = std::max(static_cast<double>(m.traces.E), bp.error_floor);
        if (e_sq > robust_k2 * level) w_fit = RobustWeight(w, e_sq, level, robust_k2, p.rls);
      }
      RlsStep st;
      if (!RlsUpdate(&rls, x, y, w_fit, p.rls, &st)) continue;
      const double e_sq = st.e[0] * st.e[0] + st.e[1] * st.e[1] + st.e[2] * st.e[2];
      const bool surprise =
          p.change_ratio > 0 && m.traces.n >= bp.min_samples &&
          e_sq > p.change_ratio * std::max(static_cast<double>(m.traces.E), bp.error_floor);
      if (surprise && w > 0.5 && ++m.surprises >= p.change_run) {
        rls.P = p.rls.p_initial * Eigen::Matrix3d::Identity();
        rls.lambda = p.rls.lambda_initial;
        m.traces = BandwidthTraces{};
        m.saturated_samples = 0;
        m.surprises = 0;
        ++m.resets;
      } else if (!surprise && w > 0.5) {
        m.surprises = 0;
      }
      if (!surprise) {
        UpdateBandwidth(&m, w, xbar.x() * xbar.x() + xbar.y() * xbar.y(), e_sq, st.lambda_eff, bp);
      }
      m.b = static_cast<float>(std::min<double>(m.b, p.b_cap));
      if (s.flags && (s.flags[i] & core::kSampleSaturated)) ++m.saturated_samples;
    }
    m.rls = PackedRls::Pack(rls);
  }
}

}  // namespace relume::illum
