#include "lib/illum/model_pruning.h"

#include <algorithm>
#include <cmath>
#include <numeric>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_reduce.h>
#include <tbb/parallel_sort.h>

#include "lib/illum/pixel_query.h"

namespace relume::illum {
namespace {

// Spreads the low 21 bits of v to every third bit.
uint64_t Spread3(uint64_t v) {
  v &= 0x1fffff;
  v = (v | v << 32) & 0x1f00000000ffffull;
  v = (v | v << 16) & 0x1f0000ff0000ffull;
  v = (v | v << 8) & 0x100f00f00f00f00full;
  v = (v | v << 4) & 0x10c30c30c30c30c3ull;
  v = (v | v << 2) & 0x1249249249249249ull;
  return v;
}

// The field's model ids, sorted by the Z order (Morton code) of the grid cells of their centres.
std::vector<uint32_t> InZOrder(const IlluminationField& field) {
  const size_t n = field.models();
  std::vector<uint32_t> ids(n);
  std::iota(ids.begin(), ids.end(), 0u);
  const ModelGrid* grid = field.grid();
  if (!grid || n == 0) return ids;
  // Cells counted from the lowest, so that the codes' bits stay non-negative.
  using Cell = ModelGrid::Cell;
  const Cell lo = tbb::parallel_reduce(
      tbb::blocked_range<size_t>(0, n, 4096), grid->CellOf(field.model(0).x_c),
      [&](const auto& r, Cell low) {
        for (size_t i = r.begin(); i != r.end(); ++i) {
          const Cell c = grid->CellOf(field.model(i).x_c);
          low = {std::min(low.ix, c.ix), std::min(low.iy, c.iy), std::min(low.iz, c.iz)};
        }
        return low;
      },
      [](const Cell& a, const Cell& b) {
        return Cell{std::min(a.ix, b.ix), std::min(a.iy, b.iy), std::min(a.iz, b.iz)};
      });
  std::vector<std::pair<uint64_t, uint32_t>> keyed(n);
  tbb::parallel_for(tbb::blocked_range<size_t>(0, n, 4096), [&](const auto& r) {
    for (size_t i = r.begin(); i != r.end(); ++i) {
      const Cell c = grid->CellOf(field.model(i).x_c);
      keyed[i] = {Spread3(static_cast<uint64_t>(c.ix - lo.ix)) |
                      Spread3(static_cast<uint64_t>(c.iy - lo.iy)) << 1 |
                      Spread3(static_cast<uint64_t>(c.iz - lo.iz)) << 2,
                  static_cast<uint32_t>(i)};
    }
  });
  tbb::parallel_sort(keyed.begin(), keyed.end());
  for (size_t i = 0; i < n; ++i) ids[i] = keyed[i].second;
  return ids;
}

}  // namespace

std::vector<RemovalCost> RemovalCosts(const IlluminationField& field) {
  const QueryParams& q = field.params();
  const double cos_gate = std::cos(q.gate.max_normal_angle_deg * M_PI / 180.0);
  const size_t n = field.models();
  std::vector<RemovalCost> out(n);
  // The models in Z order of their grid cells, so that a group's points lie close together and
  // share their candidates (room_a at 60 MB: 105 ms a round in id order, which follows the
  // frames' pixel order), in runs, each run's points asked of the field at once, each point
  // without its own model; the model's own term is added after.
  const std::vector<uint32_t> by_cell = InZOrder(field);
  constexpr size_t kRun = 8192, kPoints = 5;
  std::vector<Eigen::Vector3f> x(kRun * kPoints), normal(kRun * kPoints), others(kRun * kPoints);
  std::vector<float> weight(kRun * kPoints);
  std::vector<uint32_t> self(kRun * kPoints), order(kRun * kPoints);
  std::iota(order.begin(), order.end(), 0u);
  PixelQuery query;
  for (size_t first = 0; first < n; first += kRun) {
    const size_t models = std::min(kRun, n - first), points = kPoints * models;
    tbb::parallel_for(tbb::blocked_range<size_t>(0, models, 512), [&](const auto& r) {
      for (size_t k = r.begin(); k != r.end(); ++k) {
        const LocalModel& m = field.model(by_cell[first + k]);
        const double b = m.b;
        const Eigen::Vector3d u = m.t_u.cast<double>() * b, v = m.t_v().cast<double>() * b;
        const Eigen::Vector3d p[kPoints] = {m.x_c, m.x_c + u, m.x_c - u, m.x_c + v, m.x_c - v};
        for (size_t j = 0; j < kPoints; ++j) {
          x[kPoints * k + j] = p[j].cast<float>();
          normal[kPoints * k + j] = m.N_c;
          self[kPoints * k + j] = by_cell[first + k];
        }
      }
    });
    query.RunGroupsExcluding(field, x.data(), normal.data(), self.data(), points, order.data(),
                             points, others.data(), weight.data());
    tbb::parallel_for(tbb::blocked_range<size_t>(0, models, 512), [&](const auto& r) {
      for (size_t k = r.begin(); k != r.end(); ++k) {
        const LocalModel& m = field.model(by_cell[first + k]);
        double change = 0;
        bool any_hole = false;
        for (size_t j = 0; j < kPoints; ++j) {
          const size_t i = kPoints * k + j;
          // The model's own weight and prediction at the point, as Eq. 4 takes them.
          const Eigen::Vector3d p = x[i].cast<double>();
          Eigen::Vector2d xbar = Eigen::Vector2d::Zero();
          double w = m.Weight(p, m.N_c, q.gate, cos_gate, &xbar);
          if (!(w > q.query_eps)) w = 0;
          const Eigen::Vector3d y = w > 0 ? m.Predict(xbar) : Eigen::Vector3d::Zero();
          // Where no other model answers, removing it leaves a hole: L_without = 0.
          const bool hole = !(weight[i] > 0);
          const double W = hole ? 0.0 : double{weight[i]};
          const Eigen::Vector3d L =
              hole ? Eigen::Vector3d::Zero() : Eigen::Vector3d(others[i].cast<double>());
          // L_with - L_without = w (y - L) / (W + w), written so rather than as a difference.
          const Eigen::Vector3d d =
              W + w > 0 ? Eigen::Vector3d(w * (y - L) / (W + w)) : Eigen::Vector3d::Zero();
          change += d.squaredNorm();
          any_hole |= hole;
        }
        change /= kPoints;
        RemovalCost& c = out[by_cell[first + k]];
        c.cost = std::isfinite(change) ? double{m.b} * m.b * change : 0.0;
        // Both sum the three channels.
        c.redundant = !any_hole && change <= std::max(0.0f, m.traces.E);
      }
    });
  }
  return out;
}

std::vector<uint32_t> PickRemovals(const ModelStore& store, const ModelGrid& grid,
                                   const WeightGate& gate, double query_eps,
                                   const std::vector<RemovalCost>& costs, size_t count) {
  const double cos_gate = std::cos(gate.max_normal_angle_deg * M_PI / 180.0);
  std::vector<uint32_t> order(costs.size());
  std::iota(order.begin(), order.end(), 0u);
  // Ties (equal costs) fall to the lower id, so the pick is reproducible.
  auto cheaper = [&](uint32_t a, uint32_t b) {
    return costs[a].cost < costs[b].cost || (costs[a].cost == costs[b].cost && a < b);
  };
  // Only the cheapest are walked: they are sorted, a few times the count of them first (a pick
  // locks out its few neighbours), and the rest only if the walk gets that far. Sorting every
  // model took a sixth of a prune (room_a at 60 MB: 50 of 330 ms a round).
  size_t sorted = std::min(order.size(), 4 * count + 1024);
  std::nth_element(order.begin(), order.begin() + sorted, order.end(), cheaper);
  std::sort(order.begin(), order.begin() + sorted, cheaper);
  std::vector<uint8_t> locked(costs.size(), 0);
  std::vector<uint32_t> picked;
  for (size_t k = 0; k < order.size(); ++k) {
    if (k == sorted) {
      std::sort(order.begin() + sorted, order.end(), cheaper);
      sorted = order.size();
    }
    const uint32_t id = order[k];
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

std::vector<Absorption> Absorptions(const ModelStore& store, const ModelGrid& grid,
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
  std::vector<Absorption> out;
  for (size_t i = 0; i < store.size(); ++i) {
    if (grown_b[i] > store[i].b) out.push_back({static_cast<uint32_t>(i), grown_b[i]});
  }
  if (absorbed) *absorbed = found;
  return out;
}

}  // namespace relume::illum
