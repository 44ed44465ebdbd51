#include "lib/illum/illumination_field.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

namespace relume::illum {

IlluminationField::IlluminationField(std::vector<std::shared_ptr<const ModelChunk>> chunks,
                                     size_t models, std::shared_ptr<const ModelGrid> grid,
                                     QueryParams params, uint64_t version, const ChunkKeys* keys)
    : chunks_(std::move(chunks)),
      models_(models),
      grid_(std::move(grid)),
      params_(params),
      cos_gate_(std::cos(params.gate.max_normal_angle_deg * M_PI / 180.0)),
      version_(version),
      reach_(params.gate, params.query_eps) {
  if (models_ > 0) key_origin_ = model(0).x_c;
  // The chunks' keys bound the same weight with the same gate (a learner's snapshot takes the
  // learner's gate): every model the field may blend passes them.
  if (keys && keys->eps == params.query_eps) {
    key_origin_ = keys->origin;
    for (const auto& c : chunks_) key_chunks_.push_back(c->keys.data());
    keys_ = {key_chunks_.data()};
    keys_ready_.store(true, std::memory_order_release);
  }
}

void IlluminationField::PrepareForQueries() const {
  if (keys_ready_.load(std::memory_order_acquire)) return;
  std::call_once(keys_once_, [&] {
    own_keys_.resize(models_);
    // A query point lies in a cell its candidates' supports reach: within a support and a cell
    // diagonal of each centre, which bounds the float rounding of their difference.
    const double search_m = grid_ ? 2 * std::sqrt(3.0) * grid_->cell_m() : 0.0;
    // Isolated: the first query often comes from a parallel loop's task, and a thread waiting
    // here must not take another of its tasks, which would ask for the keys again and wait on
    // itself.
    tbb::this_task_arena::isolate([&] {
      tbb::parallel_for(tbb::blocked_range<size_t>(0, models_, 4096), [&](const auto& r) {
        for (size_t i = r.begin(); i != r.end(); ++i) {
          const LocalModel& m = model(i);
          own_keys_[i] = reach_.Key(m, key_origin_, search_m + reach_.reach_per_b * m.b);
        }
      });
    });
    for (size_t i = 0; i < models_; i += ModelStore::kChunk) key_chunks_.push_back(&own_keys_[i]);
    keys_ = {key_chunks_.data()};
    keys_ready_.store(true, std::memory_order_release);
  });
}

double IlluminationField::QueryD(const Eigen::Vector3d& x, const Eigen::Vector3f& n,
                                 Eigen::Vector3d* L) const {
  if (!x.allFinite() || !n.allFinite()) return 0.0;
  Eigen::Vector3d acc = Eigen::Vector3d::Zero();
  const double W = ForEachModelAt(
      x, n, [&](const LocalModel& m, double w) { acc += w * m.Predict(m.Tangent(x)); });
  if (W <= 0) return 0.0;
  *L = acc / W;
  return W;
}

bool IlluminationField::Query(const Eigen::Vector3f& x, const Eigen::Vector3f& n,
                              Eigen::Vector3f* L) const {
  Eigen::Vector3d l;
  if (QueryD(x.cast<double>(), n, &l) <= 0 || !l.allFinite()) return false;
  *L = l.cast<float>();
  return true;
}

void IlluminationField::QueryBatch(const Eigen::Vector3f* x, const Eigen::Vector3f* n, size_t count,
                                   Eigen::Vector3f* L) const {
  if (count > models_ / 16) PrepareForQueries();
  tbb::parallel_for(tbb::blocked_range<size_t>(0, count, 1024), [&](const auto& r) {
    for (size_t i = r.begin(); i != r.end(); ++i) {
      if (!Query(x[i], n[i], &L[i])) L[i].setConstant(std::numeric_limits<float>::quiet_NaN());
    }
  });
}

bool IlluminationField::QueryAffine(const Eigen::Vector3f& xf, const Eigen::Vector3f& n,
                                    float tau_max, Eigen::Vector3f* A, Eigen::Vector3f* B) const {
  if (!grid_ || !xf.allFinite() || !n.allFinite()) return false;
  const Eigen::Vector3d x = xf.cast<double>();
  const std::vector<uint32_t>* cand = grid_->Candidates(x);
  if (!cand) return false;
  double W = 0;
  Eigen::Vector3d a = Eigen::Vector3d::Zero(), b = Eigen::Vector3d::Zero();
  for (uint32_t id : *cand) {
    if (id >= models_) continue;
    const LocalModel& m = model(id);
    const double w = m.Weight(x, n, params_.gate, cos_gate_);
    if (w <= params_.query_eps) continue;
    W += w;
    Eigen::Vector3d y = m.Predict(m.Tangent(x));
    const Eigen::Vector3d beta0 = m.Intercept();
    for (int c = 0; c < 3; ++c) {
      if (beta0[c] > tau_max) {
        y[c] += tau_max - beta0[c];
        b[c] += w;
      }
    }
    a += w * y;
  }
  if (W <= 0) return false;
  const Eigen::Vector3f af = (a / W).cast<float>(), bf = (b / W).cast<float>();
  if (!af.allFinite() || !bf.allFinite()) return false;
  *A = af;
  *B = bf;
  return true;
}

size_t IlluminationField::SaturatedModels(float tau_max) const {
  size_t count = 0;
  for (size_t i = 0; i < models_; ++i) count += model(i).Intercept().maxCoeff() > tau_max;
  return count;
}

size_t IlluminationField::MemoryBytes() const {
  // The chunks' keys where they serve, else those built.
  const size_t keys = !keyed()            ? 0
                      : own_keys_.empty() ? models_ * sizeof(ReachKey)
                                          : own_keys_.capacity() * sizeof(ReachKey);
  return models_ * sizeof(LocalModel) + (grid_ ? grid_->MemoryBytes() : 0) + keys;
}

}  // namespace relume::illum
