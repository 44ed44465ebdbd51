#include "lib/illum/model_replay.h"

#include <algorithm>
#include <cmath>
#include <numeric>

#include "lib/geometry/sample_flags.h"

namespace relume::illum {

uint32_t ReplayStride(uint32_t n) {
  if (n < 3) return 1;
  uint32_t s = static_cast<uint32_t>(n * 0.6180339887498949);
  while (s > 1 && std::gcd(s, n) != 1) --s;
  return std::max<uint32_t>(s, 1);
}

namespace {

constexpr int kLanes = 8;

// The lanes' RLS state, lane index innermost, so that each step below is one short loop over
// the lanes. P is stored as its six distinct entries (00, 01, 02, 11, 12, 22); beta(r, c) as
// B[3 r + c] (r: intercept, slope u, slope v; c: channel).
struct Lanes {
  double P[6][kLanes];
  double B[9][kLanes];
  double lambda[kLanes];
  uint64_t updates[kLanes];
  LocalModel* m[kLanes];
  uint32_t k[kLanes], n[kLanes], stride[kLanes], j[kLanes], r[kLanes];
  bool active[kLanes];
};

void Load(Lanes* L, int l, LocalModel* m, size_t k, uint32_t n, bool golden) {
  const RlsState s = m->rls.Unpack();
  const int idx[6][2] = {{0, 0}, {0, 1}, {0, 2}, {1, 1}, {1, 2}, {2, 2}};
  for (int q = 0; q < 6; ++q) L->P[q][l] = s.P(idx[q][0], idx[q][1]);
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) L->B[3 * r + c][l] = s.beta(r, c);
  }
  L->lambda[l] = s.lambda;
  L->updates[l] = s.updates;
  L->m[l] = m;
  L->k[l] = static_cast<uint32_t>(k);
  L->n[l] = n;
  L->stride[l] = golden ? ReplayStride(n) : 1;
  L->j[l] = 0;
  L->r[l] = 0;
  L->active[l] = true;
}

void Store(const Lanes& L, int l) {
  RlsState s;
  s.P << L.P[0][l], L.P[1][l], L.P[2][l], L.P[1][l], L.P[3][l], L.P[4][l], L.P[2][l], L.P[4][l],
      L.P[5][l];
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) s.beta(r, c) = L.B[3 * r + c][l];
  }
  s.lambda = L.lambda[l];
  s.updates = L.updates[l];
  L.m[l]->rls = PackedRls::Pack(s);
}

}  // namespace

void ReplayModels(const ReplayParams& p, const ReplaySamples& s, LocalModel* const* models,
                  const uint32_t* list, const uint32_t* offset, size_t begin, size_t end) {
  Lanes L;
  size_t next = begin;
  auto refill = [&](int l) {
    while (next < end) {
      const size_t k = next++;
      const uint32_t n = offset[k + 1] - offset[k];
      if (n == 0) continue;
      Load(&L, l, models[k], k, n, p.golden_stride);
      return;
    }
    L.active[l] = false;
  };
  for (int l = 0; l < kLanes; ++l) refill(l);

  const RlsParams& rp = p.rls;
  const BandwidthParams& bp = p.bandwidth;
  const double tau = rp.lambda_tau, lambda_step = (1 - rp.lambda_tau) * rp.lambda_final;
  // Per lane, this step: sample, weight, tangent coordinates, radiance, and what held.
  uint32_t sample[kLanes];
  double w[kLanes], u[kLanes], v[kLanes], y[3][kLanes];
  double lam[kLanes], px[3][kLanes], inv_denom[kLanes], K[3][kLanes], e[3][kLanes];
  double Pn[6][kLanes];
  bool ok[kLanes];

  for (;;) {
    bool any = false;
    // Weigh the lanes' next samples (the gate, the tangent frame and expf; scalar).
    for (int l = 0; l < kLanes; ++l) {
      ok[l] = false;
      w[l] = 1, u[l] = 0, v[l] = 0, y[0][l] = y[1][l] = y[2][l] = 0;  // inert for idle lanes
      if (!L.active[l]) continue;
      any = true;
      const uint32_t i = list[offset[L.k[l]] + L.r[l]];
      L.r[l] =
          L.r[l] + L.stride[l] >= L.n[l] ? L.r[l] + L.stride[l] - L.n[l] : L.r[l] + L.stride[l];
      sample[l] = i;
      Eigen::Vector2d xbar;
      const double wl = L.m[l]->Weight(s.position_world[i].cast<double>(), s.normal_world[i],
                                       p.gate, p.cos_gate, &xbar);
      const Eigen::Vector3f& yl = s.radiance[i];
      // RlsUpdate's refusals: a negligible weight, non-finite input.
      if (!(wl >= rp.min_weight) || !std::isfinite(wl) || !xbar.allFinite() || !yl.allFinite())
        continue;
      ok[l] = true;
      w[l] = wl, u[l] = xbar.x(), v[l] = xbar.y();
      for (int c = 0; c < 3; ++c) y[c][l] = yl[c];
    }
    if (!any) break;

    // Weighted RLS (Eq. 6-7), RlsUpdate's arithmetic, all lanes at once.
    for (int l = 0; l < kLanes; ++l) {
      lam[l] = rp.weighted_forgetting && ok[l] ? ForgettingPower(L.lambda[l], w[l]) : L.lambda[l];
    }
    for (int l = 0; l < kLanes; ++l) {
      px[0][l] = L.P[0][l] + L.P[1][l] * u[l] + L.P[2][l] * v[l];
      px[1][l] = L.P[1][l] + L.P[3][l] * u[l] + L.P[4][l] * v[l];
      px[2][l] = L.P[2][l] + L.P[4][l] * u[l] + L.P[5][l] * v[l];
    }
    for (int l = 0; l < kLanes; ++l) {
      const double denom = lam[l] / w[l] + (px[0][l] + u[l] * px[1][l] + v[l] * px[2][l]);
      ok[l] = ok[l] && denom > 0 && std::isfinite(denom);
      inv_denom[l] = 1 / denom;
    }
    for (int l = 0; l < kLanes; ++l) {
      for (int q = 0; q < 3; ++q) K[q][l] = px[q][l] * inv_denom[l];
      for (int c = 0; c < 3; ++c) {
        e[c][l] = y[c][l] - (L.B[c][l] + L.B[3 + c][l] * u[l] + L.B[6 + c][l] * v[l]);
      }
    }
    for (int l = 0; l < kLanes; ++l) {
      const double il = 1 / lam[l];
      Pn[0][l] = (L.P[0][l] - K[0][l] * px[0][l]) * il;
      Pn[1][l] = (L.P[1][l] - K[0][l] * px[1][l]) * il;
      Pn[2][l] = (L.P[2][l] - K[0][l] * px[2][l]) * il;
      Pn[3][l] = (L.P[3][l] - K[1][l] * px[1][l]) * il;
      Pn[4][l] = (L.P[4][l] - K[1][l] * px[2][l]) * il;
      Pn[5][l] = (L.P[5][l] - K[2][l] * px[2][l]) * il;
    }
    for (int l = 0; l < kLanes; ++l) {
      if (!ok[l]) continue;
      // trace >= largest eigenvalue: the eigen-solve runs only when the bound may be violated.
      if (Pn[0][l] + Pn[3][l] + Pn[5][l] > rp.p_max ||
          !(std::min({Pn[0][l], Pn[3][l], Pn[5][l]}) > 0)) {
        Eigen::Matrix3d M;
        M << Pn[0][l], Pn[1][l], Pn[2][l], Pn[1][l], Pn[3][l], Pn[4][l], Pn[2][l], Pn[4][l],
            Pn[5][l];
        ClampCovariance(&M, rp.p_max);
        const int idx[6][2] = {{0, 0}, {0, 1}, {0, 2}, {1, 1}, {1, 2}, {2, 2}};
        for (int q = 0; q < 6; ++q) Pn[q][l] = M(idx[q][0], idx[q][1]);
      }
      for (int q = 0; q < 6; ++q) ok[l] = ok[l] && std::isfinite(Pn[q][l]);
    }
    for (int l = 0; l < kLanes; ++l) {
      if (!ok[l]) continue;
      for (int q = 0; q < 6; ++q) L.P[q][l] = Pn[q][l];
      for (int r = 0; r < 3; ++r) {
        for (int c = 0; c < 3; ++c) L.B[3 * r + c][l] += K[r][l] * e[c][l];
      }
      L.lambda[l] = tau * L.lambda[l] + lambda_step;
      ++L.updates[l];
    }

    // Change detection and the bandwidth step (UpdateBandwidth on the model's record).
    for (int l = 0; l < kLanes; ++l) {
      if (!ok[l]) continue;
      LocalModel& m = *L.m[l];
      const double e_sq = e[0][l] * e[0][l] + e[1][l] * e[1][l] + e[2][l] * e[2][l];
      // A surprise: an a-priori error far above the model's error level. It is not noise the
      // model knows, so it neither moves b nor the error level it is judged against (else the
      // level would catch up within a dozen samples, before a run could complete, and the large
      // errors of a light change would read as detail and shrink b).
      const bool surprise =
          p.change_ratio > 0 && m.traces.n >= bp.min_samples &&
          e_sq > p.change_ratio * std::max(static_cast<double>(m.traces.E), bp.error_floor);
      if (surprise && w[l] > 0.5 && ++m.surprises >= p.change_run) {
        // The light here changed: covariance resetting. A forgetting factor alone would keep a
        // fixed share of the old evidence (prod lambda_k converges), so the estimate would stall
        // short of the new value.
        for (int q = 0; q < 6; ++q) L.P[q][l] = (q == 0 || q == 3 || q == 5) ? rp.p_initial : 0;
        L.lambda[l] = rp.lambda_initial;
        m.traces = BandwidthTraces{};
        m.surprises = 0;
        ++m.resets;
      } else if (!surprise && w[l] > 0.5) {
        m.surprises = 0;
      }
      if (!surprise) UpdateBandwidth(&m, w[l], u[l] * u[l] + v[l] * v[l], e_sq, lam[l], bp);
      m.b = static_cast<float>(std::min<double>(m.b, p.b_cap));
      if (s.flags && (s.flags[sample[l]] & geometry::kSampleSaturated)) ++m.saturated_samples;
    }

    for (int l = 0; l < kLanes; ++l) {
      if (!L.active[l] || ++L.j[l] < L.n[l]) continue;
      Store(L, l);
      refill(l);
    }
  }
}

void ReplayModelsReference(const ReplayParams& p, const ReplaySamples& s, LocalModel* const* models,
                           const uint32_t* list, const uint32_t* offset, size_t begin, size_t end) {
  const BandwidthParams& bp = p.bandwidth;
  for (size_t k = begin; k < end; ++k) {
    LocalModel& m = *models[k];
    RlsState rls = m.rls.Unpack();
    const uint32_t n = offset[k + 1] - offset[k];
    const uint32_t stride = p.golden_stride ? ReplayStride(n) : 1;
    for (uint32_t j = 0, r = 0; j < n; ++j, r = r + stride >= n ? r + stride - n : r + stride) {
      const uint32_t i = list[offset[k] + r];
      Eigen::Vector2d xbar;
      const double w = m.Weight(s.position_world[i].cast<double>(), s.normal_world[i], p.gate,
                                p.cos_gate, &xbar);
      if (w < p.rls.min_weight) continue;
      RlsStep st;
      if (!RlsUpdate(&rls, Eigen::Vector3d(1.0, xbar.x(), xbar.y()), s.radiance[i].cast<double>(),
                     w, p.rls, &st))
        continue;
      const double e_sq = st.e[0] * st.e[0] + st.e[1] * st.e[1] + st.e[2] * st.e[2];
      const bool surprise =
          p.change_ratio > 0 && m.traces.n >= bp.min_samples &&
          e_sq > p.change_ratio * std::max(static_cast<double>(m.traces.E), bp.error_floor);
      if (surprise && w > 0.5 && ++m.surprises >= p.change_run) {
        rls.P = p.rls.p_initial * Eigen::Matrix3d::Identity();
        rls.lambda = p.rls.lambda_initial;
        m.traces = BandwidthTraces{};
        m.surprises = 0;
        ++m.resets;
      } else if (!surprise && w > 0.5) {
        m.surprises = 0;
      }
      if (!surprise) {
        UpdateBandwidth(&m, w, xbar.x() * xbar.x() + xbar.y() * xbar.y(), e_sq, st.lambda_eff, bp);
      }
      m.b = static_cast<float>(std::min<double>(m.b, p.b_cap));
      if (s.flags && (s.flags[i] & geometry::kSampleSaturated)) ++m.saturated_samples;
    }
    m.rls = PackedRls::Pack(rls);
  }
}

}  // namespace relume::illum
