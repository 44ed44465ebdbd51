#include "lib/illum/model_pruning.h"

#include <algorithm>
#include <cmath>
#include <numeric>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

namespace relume::illum {
namespace {

// The keys' test, looser than the exact weight on every count (half the weight threshold, a
// hundredth of a degree and 1e-4 of the plane gate wider), so that it only skips the records of
// models the exact test would refuse: the costs are those of weighing every candidate, to the bit.
struct KeyFilter {
  KeyFilter(const WeightGate& gate, double query_eps, const Eigen::Vector3d& key_origin)
      : test(WeightGate{gate.max_normal_angle_deg + 0.01,
                        gate.plane_distance_bandwidths * (1 + 1e-4)},
             0.5 * query_eps),
        origin(key_origin) {}
  ReachTest test;
  Eigen::Vector3d origin;
};

// Eq. 4 at x (normal n) with and without model `self`; false where no model other than self
// answers (then *without is zero).
void WithAndWithout(const ModelStore& store, const ModelGrid& grid, const WeightGate& gate,
                    double cos_gate, double query_eps, const KeyFilter& filter, uint32_t self,
                    const Eigen::Vector3d& x, const Eigen::Vector3f& n, Eigen::Vector3d* with,
                    Eigen::Vector3d* without, bool* hole) {
  double W = 0, w_self = 0;
  Eigen::Vector3d acc = Eigen::Vector3d::Zero(), acc_self = Eigen::Vector3d::Zero();
  const KeyTable keys = store.keys();
  const Eigen::Vector3f x_rel = (x - filter.origin).cast<float>();
  if (const std::vector<uint32_t>* cand = grid.Candidates(x)) {
    for (uint32_t id : *cand) {
      if (id >= store.size() || !filter.test.Exceeds(keys[id], x_rel, n)) continue;
      const LocalModel& m = store[id];
      const double w = m.Weight(x, n, gate, cos_gate);
      if (w <= query_eps) continue;
      const Eigen::Vector3d y = m.Predict(m.Tangent(x));
      W += w;
      acc += w * y;
      if (id == self) {
        w_self = w;
        acc_self = w * y;
      }
    }
  }
  *with = W > 0 ? Eigen::Vector3d(acc / W) : Eigen::Vector3d::Zero();
  // The other models' weights each exceed query_eps, so any left means an answer.
  *hole = !(W - w_self > 0.5 * query_eps);
  *without = *hole ? Eigen::Vector3d::Zero() : Eigen::Vector3d((acc - acc_self) / (W - w_self));
}

}  // namespace

std::vector<RemovalCost> RemovalCosts(const ModelStore& store, const ModelGrid& grid,
                                      const WeightGate& gate, double query_eps,
                                      const Eigen::Vector3d& key_origin) {
  const double cos_gate = std::cos(gate.max_normal_angle_deg * M_PI / 180.0);
  const KeyFilter filter(gate, query_eps, key_origin);
  std::vector<RemovalCost> out(store.size());
  tbb::parallel_for(tbb::blocked_range<size_t>(0, store.size(), 512), [&](const auto& r) {
    for (size_t i = r.begin(); i != r.end(); ++i) {
      const LocalModel& m = store[i];
      const double b = m.b;
      const Eigen::Vector3d u = m.t_u.cast<double>() * b, v = m.t_v().cast<double>() * b;
      const Eigen::Vector3d points[5] = {m.x_c, m.x_c + u, m.x_c - u, m.x_c + v, m.x_c - v};
      double change = 0;
      bool any_hole = false;
      for (const Eigen::Vector3d& p : points) {
        Eigen::Vector3d with, without;
        bool hole = false;
        WithAndWithout(store, grid, gate, cos_gate, query_eps, filter, static_cast<uint32_t>(i), p,
                       m.N_c, &with, &without, &hole);
        change += (with - without).squaredNorm();
        any_hole |= hole;
      }
      change /= 5;
      RemovalCost& c = out[i];
      c.cost = std::isfinite(change) ? b * b * change : 0.0;
      // Both sum the three channels.
      c.redundant = !any_hole && change <= std::max(0.0f, m.traces.E);
    }
  });
  return out;
}

std::vector<uint32_t> PickRemovals(const ModelStore& store, const ModelGrid& grid,
                                   const WeightGate& gate, double query_eps,
                                   const std::vector<RemovalCost>& costs, size_t count) {
  const double cos_gate = std::cos(gate.max_normal_angle_deg * M_PI / 180.0);
  std::vector<uint32_t> order(costs.size());
  std::iota(order.begin(), order.end(), 0u);
  // Ties (equal costs) fall to the lower id, so the pick is reproducible.
  std::stable_sort(order.begin(), order.end(),
                   [&](uint32_t a, uint32_t b) { return costs[a].cost < costs[b].cost; });
  std::vector<uint8_t> locked(costs.size(), 0);
  std::vector<uint32_t> picked;
  for (uint32_t id : order) {
    if (picked.size() >= count) break;
    if (locked[id]) continue;
    picked.push_back(id);
    locked[id] = 1;
    const LocalModel& m = store[id];
    if (const std::vector<uint32_t>* cand = grid.Candidates(m.x_c)) {
      for (uint32_t other : *cand) {
        if (other >= store.size()) continue;
        const LocalModel& o = store[other];
        if (o.Weight(m.x_c, m.N_c, gate, cos_gate) > query_eps ||
            m.Weight(o.x_c, o.N_c, gate, cos_gate) > query_eps)
          locked[other] = 1;
      }
    }
  }
  return picked;
}

std::vector<LocalModel> RemoveAndAbsorb(const ModelStore& store, const ModelGrid& grid,
                                        const WeightGate& gate, double query_eps, double b_cap,
                                        const std::vector<uint32_t>& picked, size_t* absorbed) {
  const double cos_gate = std::cos(gate.max_normal_angle_deg * M_PI / 180.0);
  // A support of radius reach_per_b * b (where the weight falls to query_eps).
  const double reach_per_b = std::sqrt(2 * std::log(1 / query_eps));
  std::vector<uint8_t> removed(store.size(), 0);
  for (uint32_t id : picked) removed[id] = 1;
  std::vector<float> grown_b(store.size(), 0.0f);
  size_t found = 0;
  for (uint32_t id : picked) {
    const LocalModel& m = store[id];
    uint32_t best = UINT32_MAX;
    double best_w = 0;
    if (const std::vector<uint32_t>* cand = grid.Candidates(m.x_c)) {
      for (uint32_t other : *cand) {
        if (other >= store.size() || removed[other]) continue;
        const double w = store[other].Weight(m.x_c, m.N_c, gate, cos_gate);
        if (w > best_w || (w == best_w && other < best)) {
          best_w = w;
          best = other;
        }
      }
    }
    if (best == UINT32_MAX || best_w <= query_eps) continue;
    ++found;
    const LocalModel& k = store[best];
    const double d = k.Tangent(m.x_c).norm();
    const double b = std::min(b_cap, d / reach_per_b + m.b);
    grown_b[best] = std::max(grown_b[best], static_cast<float>(b));
  }
  std::vector<LocalModel> kept;
  kept.reserve(store.size() - picked.size());
  for (size_t i = 0; i < store.size(); ++i) {
    if (removed[i]) continue;
    kept.push_back(store[i]);
    if (grown_b[i] > kept.back().b) kept.back().b = grown_b[i];
  }
  if (absorbed) *absorbed = found;
  return kept;
}

}  // namespace relume::illum
