#pragma once
// IlluminationLearner: online learning of the room's Lambertian outgoing radiance with many local
// linear models (paper Sec. IV; method.md sections 2 and 3).
//
// Per frame (LearnFrame), or per slice of it (LearnerParams::slice_samples):
//   1. each valid sample finds its neighbours: models whose gated weight exceeds eps (0.1), among
//      those the grid lists for its cell (parallel, read-only);
//   2. samples with none, in pixel order, create a model at themselves (beta = 0, P = 1e5 I,
//      b from the pixel footprint), unless a model created earlier in this frame covers them;
//      this runs on one core while the models that existed update on the others (it reads and
//      writes none of them), then the new models replay their samples;
//   3. every model replays its samples of the frame in a fixed golden-ratio stride through pixel
//      order: weighted RLS (Eq. 6-7, Huber-weighted past robust_k), change detection, and a
//      bandwidth step (Eq. 8). Models are
//      independent, so this runs on all cores, several models in lockstep on each
//      (lib/illum/model_replay.h), and the result does not depend on the thread count.
// LearnStats times each phase (bench/learning_bench prints them).
// Samples with a rejection flag, and samples with NaN or Inf anywhere, are not learned from; the
// latter are counted.

#include <cstdint>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "lib/illum/bandwidth.h"
#include "lib/illum/illumination_field.h"
#include "lib/illum/local_model.h"
#include "lib/illum/model_grid.h"
#include "lib/illum/model_pruning.h"
#include "lib/illum/model_replay.h"
#include "lib/illum/model_store.h"
#include "lib/illum/reach_key.h"
#include "lib/illum/rls.h"

namespace relume::illum {

struct LearnerParams {
  RlsParams rls;
  BandwidthParams bandwidth;
  WeightGate gate;
  double eps = 0.1;              // neighbour weight threshold
  double search_radius_m = 0.2;  // no model reaches farther (b is capped below half of it)
  // Eq. 4 ignores models weighing less. Equal to eps by default: a model answers only where its
  // samples could reach it, never by extrapolating its linear fit past its own support.
  double query_eps = 0.1;
  // Initial bandwidth: initial_bandwidth_px pixel footprints at the sample's distance, or
  // initial_bandwidth_m when the frame carries no focal length. It sets the model density, so
  // memory against accuracy, at nearly the same learning time (bench/README.md); 1.5 px keeps a
  // long sequence well inside a 400 MB budget.
  double initial_bandwidth_px = 1.5;
  double initial_bandwidth_m = 0.01;
  // 0: three times the support radius of the first frame's median bandwidth. Larger cells list
  // each model in fewer cells, and the reach keys reject the extra candidates cheaply; beyond 3x
  // the index shrinks little more (bench/README.md).
  double grid_cell_m = 0;  // otherwise within IlluminationLearner::GridCellRange()
  double tau_max = 0.95;   // LocalModel::SaturatedChannels's threshold on the intercepts
  // Change detection (our addition; the paper's lambda -> 0.9999 forgets over ~10^4 samples):
  // change_run samples in a row whose a-priori squared error exceeds change_ratio times the
  // model's error level reset its covariance and forgetting, so a model whose light changed
  // follows within a frame or two. A run, not one sample, so that an outlier cannot wipe a model.
  // change_ratio = 0 disables it.
  double change_ratio = 25.0;
  int change_run = 3;
  // Huber weight on the update (not on the change detection): a sample whose a-priori error is
  // beyond robust_k times the model's error level (RMS) is taken with its weight scaled by
  // robust_k level / |e|, so that one misregistered or overexposed sample drags a settled model
  // by a bounded amount. A run of them is a change, and resets the model as before. 0 = off.
  // Chosen by measurement on the sim scenes: at 3 and 5 the steep light round a lamp reads as
  // outliers, and the bright scene's lamp is fitted 20 to 37 % high (13 % at 10, as with none).
  double robust_k = 10.0;
  bool shuffle_samples =
      true;  // replay a model's samples in golden-ratio stride, not raster, order
  // The memory the learner may hold (MemoryBytes: records, index, keys, scratch), megabytes;
  // 0: no limit. A frame creates no model that would take it past the budget (those samples
  // wait for a later frame); once a frame leaves it above budget_prune_at of the budget, the
  // models whose removal raises the error least (lib/illum/model_pruning.h) are removed until
  // budget_prune_to of it is left, which leaves room for the next frames' new surface. Chosen
  // by measurement (bench/README.md): against 0.9 and 0.8, 0.95 and 0.9 gained on room_a at
  // 16, 32 and 60 MB, room_c at 32 and 64, and the sim sequences at 8 and 16, all but sim_real
  // at 8 MB (-0.06 dB); each removal costs the field, so the fewer a budget forces, the better.
  double memory_budget_mb = 0;
  double budget_prune_at = 0.95;
  double budget_prune_to = 0.9;
  // Each time pruning has to remove models that are not redundant, the models created
  // afterwards start this much wider (up to the bandwidth cap): a budget that cannot hold the
  // room at initial_bandwidth_px covers the rest with fewer, larger models. 1 = off. Chosen by
  // measurement on room_a and a sim sequence (bench/README.md): 1.25 lifted room_a's
  // memory_sweep at 16 and 32 MB from 26.9 and 29.1 dB to 30.6 and 32.9 dB, and left 64 MB at
  // 34.1.
  double budget_widen = 1.25;
  // A frame may be learned in slices of this many samples (pixel order), one after the other,
  // so that the per-frame buffers (about 60 bytes a sample: the (model, sample) pairs above
  // all) hold a slice, not the frame. room_a (640x480): 30 MB of buffers for whole frames, 4 MB
  // in slices of 32768, at the same PSNR (35.07 dB) and learning time; but the sim scenes'
  // emitter fits moved by up to 20 % (tests/render/sim_emitters_test.cpp), so whole frames stay
  // the default. 0: whole frames, or kBudgetSliceSamples under a memory budget.
  size_t slice_samples = 0;
  static constexpr size_t kBudgetSliceSamples = size_t{1} << 15;
};

// Throws core::ParamError naming the first parameter (by its own name, e.g. "b_max") that the
// learner cannot work with.
void Validate(const LearnerParams& params);

// One frame of samples, structure of arrays (as msgs::SurfaceSamples carries them).
struct SampleBatch {
  const Eigen::Vector3f* position_world = nullptr;
  const Eigen::Vector3f* normal_world = nullptr;
  const Eigen::Vector3f* radiance = nullptr;
  const uint8_t* flags = nullptr;  // may be null: all valid
  const float* weight = nullptr;   // may be null: all 1; scales each sample's update weight
  size_t count = 0;
  Eigen::Vector3d camera_centre_world = Eigen::Vector3d::Zero();
  double focal_px = 0;  // 0: unknown
};

struct LearnStats {
  size_t samples = 0;
  size_t used = 0;  // learned from: not rejected, nor deferred over the budget
  size_t rejected_flagged = 0;
  size_t rejected_nonfinite = 0;
  size_t created = 0;
  size_t updated_models = 0;  // summed over a frame's slices (a model may count in several)
  size_t pairs = 0;           // (model, sample) updates
  // The memory budget's work: models removed, as redundant (their neighbours predict them as
  // well) or for room only, and orphan samples given no model because the budget was reached.
  size_t pruned_redundant = 0, pruned_for_budget = 0, orphans_over_budget = 0;
  // Samples not learned (left for a later frame) because the budget had no room for their
  // (model, sample) pairs in the frame's buffers.
  size_t deferred_over_budget = 0;
  // Prunes, and their rounds (each a RemovalCosts over every model: what a prune costs).
  size_t prunes = 0, prune_rounds = 0;
  // Wall time of the phases, milliseconds: neighbour search, creation, bucketing, updates
  // (creation runs inside the updates' time, beside the existing models' updates).
  double neighbours_ms = 0, create_ms = 0, bucket_ms = 0, update_ms = 0;
  double prune_ms = 0;  // removing models for the memory budget (0 when none were)
};

class IlluminationLearner {
 public:
  // Throws core::ParamError (Validate).
  explicit IlluminationLearner(const LearnerParams& params = {});
  ~IlluminationLearner();
  IlluminationLearner(IlluminationLearner&&) noexcept;
  IlluminationLearner& operator=(IlluminationLearner&&) noexcept;

  LearnStats LearnFrame(const SampleBatch& batch);

  // An immutable view for rendering and feedback; cheap (shares chunks copy-on-write).
  std::shared_ptr<const IlluminationField> Snapshot();
  // Eq. 4 on the live state (learning thread only).
  bool Query(const Eigen::Vector3d& x, const Eigen::Vector3f& n, Eigen::Vector3d* L) const;

  size_t models() const { return store_.size(); }
  const LocalModel& model(size_t i) const { return store_[i]; }
  bool Saturated(size_t i) const;
  // What the learner holds, bytes: the records, the grid index, the reach keys and per-model
  // slots, and the per-frame buffers kept between frames. MemoryBytes() is their sum.
  struct Memory {
    size_t records = 0, index = 0, keys = 0, scratch = 0;
  };
  Memory MemoryUse() const;
  size_t MemoryBytes() const;
  // The most MemoryBytes() has been at any point of a frame where it can peak: once the frame's
  // models are created and indexed, before any are removed.
  size_t PeakMemoryBytes() const { return peak_bytes_; }
  // The factor new models' initial bandwidths carry (1 until the budget widens them).
  double creation_scale() const { return creation_scale_; }
  uint64_t version() const { return version_; }
  const LearnerParams& params() const { return params_; }
  uint64_t total_rejected_nonfinite() const { return total_nonfinite_; }
  double grid_cell_m() const { return grid_ ? grid_->cell_m() : 0.0; }
  const ModelGrid* grid() const { return grid_.get(); }
  // The origin of the store's keys (reach_key.h): the first sample the learner saw.
  const Eigen::Vector3d& key_origin() const { return key_origin_; }

  // Persistence (lib/illum/model_file.h) rebuilds a learner from saved models.
  void Restore(std::vector<LocalModel> models, double grid_cell_m);
  // Where a model of bandwidth b weighs query_eps, widened by the plane gate (metres).
  double SupportRadius(double b) const;
  // The grid cells this learner can work with, metres: from the support of b_min (the automatic
  // cell is three of them or more) to 100 search radii.
  std::pair<double, double> GridCellRange() const;

 private:
  // LearnFrame on one slice of a frame (the whole frame without a budget).
  LearnStats LearnSlice(const SampleBatch& batch);
  // LearnFrame's phases; illumination_learner.cpp states what may run beside what.
  // *starved: a block found no room under the budget for its first pairs.
  void FindNeighbours(const SampleBatch& batch, LearnStats* stats, bool* starved);
  ReplayParams ReplaySettings() const;
  // Creates at most `allowed` models; the orphans past them are counted, not modelled.
  // Handles the first `considered` orphans (pixel order; the rest are counted, not modelled).
  void CreateModels(const SampleBatch& batch, size_t first_new, size_t allowed, size_t considered,
                    LearnStats* stats);
  // How many models the memory budget leaves room for now (SIZE_MAX without a budget).
  size_t ModelsWithinBudget() const;
  // Removes models, cheapest first, until MemoryBytes() <= target_bytes or none is left.
  void Prune(size_t target_bytes, LearnStats* stats);
  // Removes the picked models (in any order) after growing their absorbers, keeping the others
  // in id order, renumbered; the index is rebuilt (returns true) where `rebuild` asks for it or
  // its cells must grow, and renumbered otherwise.
  bool Remove(const std::vector<uint32_t>& picked, const std::vector<Absorption>& grown,
              bool rebuild);
  // Whether the index lists models in a tenth more cells than a rebuild would.
  bool IndexIsLoose() const;
  size_t BytesPerModel() const;
  // What the learner holds beyond its models' share (buffers, the index's table, spare
  // capacity): what no pruning can free.
  double FixedBytes() const;
  [[noreturn]] void ThrowBudgetTooSmall(double fixed_bytes, size_t slice_samples) const;
  // Reserves the frame's buffers for what `orphans` new models and their pairs may add.
  void ReserveForOrphans(size_t orphans);
  // How many orphans the budget holds buffers for, leaving half of its room to their models.
  size_t OrphansWithinBudget() const;
  static constexpr size_t kNewPairsPerOrphan = 2;
  void BucketPairs(size_t n_models, bool new_models);
  void Replay(const ReplayParams& rp, const ReplaySamples& rs, size_t from, size_t to);
  void Insert(uint32_t id, bool fresh = false);
  // The support radius a model is indexed by (at insertion), and how many cells that lists it in.
  float InsertionRadius(const LocalModel& m) const;
  size_t CellsListing(const LocalModel& m, float inserted_radius) const;
  void EnsureGrid(const SampleBatch& batch);
  ModelGrid& MutableGrid();

  LearnerParams params_;
  double cos_gate_;
  double support_per_b_;  // SupportRadius(b) / b
  ModelStore store_;
  std::shared_ptr<ModelGrid> grid_;
  uint64_t version_ = 0;
  uint64_t total_nonfinite_ = 0;
  size_t peak_bytes_ = 0;
  // Bytes the last removal freed per model, with the index renumbered [0] or rebuilt [1]
  // (0: none yet).
  double freed_per_removal_[2] = {0, 0};
  double creation_scale_ = 1;  // initial bandwidths' factor, raised by budget_widen
  std::vector<int32_t> slot_;  // per model, this frame: its sample count, then its fill position
  // LearnFrame's other buffers, kept between frames: memory fresh from the OS every frame costs
  // more than the work done in it.
  struct FrameScratch;
  std::unique_ptr<FrameScratch> scratch_;
  ReachTest reach_;  // per model, the neighbour search's tests (lib/illum/reach_key.h)
  // The origin of the keys' float coordinates (the store keeps each model's key).
  Eigen::Vector3d key_origin_ = Eigen::Vector3d::Zero();
  bool key_origin_set_ = false;
};

}  // namespace relume::illum
