#pragma once
// IlluminationField: an immutable view of the learned models, queried by Eq. 4,
//   L(x) = sum_c w_c(x) yhat_c(x) / sum_c w_c(x),
// over the models whose gated weight at x exceeds query_eps. It shares model chunks (records and
// reach keys) and the grid with the learner (copy-on-write), so taking one costs no copy of the
// model set, and its queries need no keys of their own.

#include <algorithm>
#include <atomic>
#include <memory>
#include <mutex>
#include <vector>

#include "lib/core/radiance_field.h"
#include "lib/illum/model_grid.h"
#include "lib/illum/model_store.h"
#include "lib/illum/reach_key.h"

namespace relume::illum {

struct QueryParams {
  WeightGate gate;
  double query_eps = 1e-3;
};

// The frame the chunks' reach keys were made in: their coordinates' origin and the weight they
// bound (ReachTest). They serve the field's queries where that weight is its query_eps.
struct ChunkKeys {
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();
  double eps = 0;
};

class IlluminationField final : public core::RadianceField {
 public:
  // keys: the frame of the chunks' keys, or null where they have none the field can use (it then
  // builds its own in PrepareForQueries).
  IlluminationField(std::vector<std::shared_ptr<const ModelChunk>> chunks, size_t models,
                    std::shared_ptr<const ModelGrid> grid, QueryParams params, uint64_t version,
                    const ChunkKeys* keys = nullptr);

  bool Query(const Eigen::Vector3f& x, const Eigen::Vector3f& n, Eigen::Vector3f* L) const override;
  size_t MemoryBytes() const override;
  bool QueryAffine(const Eigen::Vector3f& x, const Eigen::Vector3f& n, float tau_max,
                   Eigen::Vector3f* A, Eigen::Vector3f* B) const override;
  size_t SaturatedModels(float tau_max) const override;
  // Builds the reach keys (below), once, where the chunks' cannot serve.
  void PrepareForQueries() const override;
  // Whether queries test candidates against reach keys (the chunks', or built).
  bool keyed() const { return keys_ready_.load(std::memory_order_acquire); }

  // Eq. 4 with double inputs, and the weight sum (0 where there is no estimate).
  double QueryD(const Eigen::Vector3d& x, const Eigen::Vector3f& n, Eigen::Vector3d* L) const;
  // Batch of points: L[i] = NaN where there is no estimate. Parallel; order-independent.
  void QueryBatch(const Eigen::Vector3f* x, const Eigen::Vector3f* n, size_t count,
                  Eigen::Vector3f* L) const;

  // fn(model, w) for each model whose gated weight w at x exceeds query_eps (those Eq. 4
  // blends), in the candidates' order; returns the sum of their weights. Where there are reach
  // keys (keyed()), the candidates are first tested against those, without a branch, and only
  // those within reach are weighed from their records: the same models, the same sums.
  template <typename Fn>
  double ForEachModelAt(const Eigen::Vector3d& x, const Eigen::Vector3f& n, Fn&& fn) const {
    const std::vector<uint32_t>* cand = grid_ ? grid_->Candidates(x) : nullptr;
    if (!cand) return 0.0;
    double W = 0;
    if (!keyed()) {
      // Each candidate's record is a likely cache miss: all are started before the first is
      // waited on, as the keyed path does for the candidates its keys leave.
      for (uint32_t id : *cand) {
        if (id < models_) __builtin_prefetch(&model(id));
      }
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
    const Eigen::Vector3f x_rel = (x - key_origin_).cast<float>();
    constexpr size_t kChunk = 64;
    const uint32_t* ids = cand->data();
    for (size_t k0 = 0; k0 < cand->size(); k0 += kChunk) {
      const size_t k1 = std::min(cand->size(), k0 + kChunk);
      uint32_t near[kChunk];
      const size_t nn = CompactReachable<true>(ids, k0, k1, keys_, reach_, x_rel, near,
                                               static_cast<uint32_t>(models_));
      // Their records are scattered (models are stored as they were created): all misses are
      // started before the first is waited on.
      for (size_t k = 0; k < nn; ++k) __builtin_prefetch(&model(near[k]));
      for (size_t k = 0; k < nn; ++k) {
        const LocalModel& m = model(near[k]);
        const double w = m.Weight(x, n, params_.gate, cos_gate_);
        if (w <= params_.query_eps) continue;
        W += w;
        fn(m, w);
      }
    }
    return W;
  }

  size_t models() const { return models_; }
  uint64_t version() const { return version_; }
  const QueryParams& params() const { return params_; }
  // Null while no model has been learned. A candidate's id may be models() or more (created
  // after this snapshot): skip it.
  const ModelGrid* grid() const { return grid_.get(); }
  const LocalModel& model(size_t i) const {
    return chunks_[i / ModelStore::kChunk]->records[i % ModelStore::kChunk];
  }

 private:
  std::vector<std::shared_ptr<const ModelChunk>> chunks_;
  size_t models_;
  std::shared_ptr<const ModelGrid> grid_;
  QueryParams params_;
  double cos_gate_;
  uint64_t version_;
  ReachTest reach_;
  Eigen::Vector3d key_origin_ = Eigen::Vector3d::Zero();
  // Every model's key, with the reach of query_eps: a candidate out of reach then costs a read of
  // 32 contiguous bytes, where its record's first line is a cache miss and Weight's early exits a
  // mispredicted branch. A learner's snapshot shares the learner's (ChunkKeys). Otherwise
  // building them reads every record, which a field asked a few thousand times never pays back,
  // so only those who query a frame's worth ask for them (PrepareForQueries).
  mutable std::atomic<bool> keys_ready_{false};
  mutable std::once_flag keys_once_;
  mutable KeyTable keys_;
  mutable std::vector<const ReachKey*> key_chunks_;
  mutable std::vector<ReachKey> own_keys_;  // built, where the chunks' cannot serve
};

}  // namespace relume::illum
