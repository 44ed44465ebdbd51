#pragma once
// IlluminationField: an immutable view of the learned models, queried by Eq. 4,
//   L(x) = sum_c w_c(x) yhat_c(x) / sum_c w_c(x),
// over the models whose gated weight at x exceeds query_eps. It shares model chunks and the grid
// with the learner (copy-on-write), so taking one costs no copy of the model set.

#include <memory>
#include <vector>

#include "lib/core/radiance_field.h"
#include "lib/illum/model_grid.h"
#include "lib/illum/model_store.h"

namespace relume::illum {

struct QueryParams {
  WeightGate gate;
  double query_eps = 1e-3;
};

class IlluminationField final : public core::RadianceField {
 public:
  IlluminationField(std::vector<std::shared_ptr<const ModelChunk>> chunks, size_t models,
                    std::shared_ptr<const ModelGrid> grid, QueryParams params, uint64_t version);

  bool Query(const Eigen::Vector3f& x, const Eigen::Vector3f& n, Eigen::Vector3f* L) const override;
  size_t MemoryBytes() const override;
  bool QueryAffine(const Eigen::Vector3f& x, const Eigen::Vector3f& n, float tau_max,
                   Eigen::Vector3f* A, Eigen::Vector3f* B) const override;
  size_t SaturatedModels(float tau_max) const override;

  // Eq. 4 with double inputs, and the weight sum (0 where there is no estimate).
  double QueryD(const Eigen::Vector3d& x, const Eigen::Vector3f& n, Eigen::Vector3d* L) const;
  // Batch of points: L[i] = NaN where there is no estimate. Parallel; order-independent.
  void QueryBatch(const Eigen::Vector3f* x, const Eigen::Vector3f* n, size_t count,
                  Eigen::Vector3f* L) const;

  // fn(model, w) for each model whose gated weight w at x exceeds query_eps (those Eq. 4
  // blends); returns the sum of their weights.
  template <typename Fn>
  double ForEachModelAt(const Eigen::Vector3d& x, const Eigen::Vector3f& n, Fn&& fn) const {
    const std::vector<uint32_t>* cand = grid_ ? grid_->Candidates(x) : nullptr;
    if (!cand) return 0.0;
    double W = 0;
    for (uint32_t id : *cand) {
      if (id >= models_) continue;  // created after this snapshot
      const LocalModel& m = model(id);
      const double w = m.Weight(x, n, params_.gate, cos_gate_);
      if (w <= params_.query_eps) continue;
      W += w;
      fn(m, w);
    }
    return W;
  }

  size_t models() const { return models_; }
  uint64_t version() const { return version_; }
  const LocalModel& model(size_t i) const {
    return (*chunks_[i / ModelStore::kChunk])[i % ModelStore::kChunk];
  }

 private:
  std::vector<std::shared_ptr<const ModelChunk>> chunks_;
  size_t models_;
  std::shared_ptr<const ModelGrid> grid_;
  QueryParams params_;
  double cos_gate_;
  uint64_t version_;
};

}  // namespace relume::illum
