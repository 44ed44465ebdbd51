#include "lib/illum/illumination_learner.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <functional>
#include <stdexcept>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_reduce.h>
#include <tbb/task_group.h>

#include "lib/core/param_error.h"
#include "lib/core/sample_flags.h"
#include "lib/illum/model_pruning.h"
#include "lib/illum/model_replay.h"

namespace relume::illum {

namespace {
constexpr size_t kBlock = 2048;  // fixed sample blocks: the partition never depends on threads
constexpr size_t kCellCache = 64;

double MsSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

using Pair = ReachPair;
}  // namespace

struct IlluminationLearner::FrameScratch {
  size_t blocks = 0;  // of kBlock samples, this frame
  std::vector<std::vector<Pair>> block_pairs;
  std::vector<std::vector<uint32_t>> block_orphans;
  std::vector<Pair> new_pairs;
  std::vector<uint32_t> touched, offset, samples;
  std::vector<uint8_t> grew;
  std::vector<LocalModel*> records;
  std::vector<const std::vector<uint32_t>*> orphan_lists;

  size_t Bytes() const {
    size_t b = new_pairs.capacity() * sizeof(Pair) +
               (touched.capacity() + offset.capacity() + samples.capacity()) * sizeof(uint32_t) +
               grew.capacity() + records.capacity() * sizeof(LocalModel*) +
               orphan_lists.capacity() * sizeof(void*);
    for (const auto& v : block_pairs) b += v.capacity() * sizeof(Pair);
    for (const auto& v : block_orphans) b += v.capacity() * sizeof(uint32_t);
    return b;
  }
};

void Validate(const LearnerParams& p) {
  auto need = [](bool ok, const char* name, const std::string& what) {
    if (!ok) throw core::ParamError(name, what);
  };
  const RlsParams& r = p.rls;
  need(r.lambda_initial > 0 && r.lambda_initial <= 1, "lambda_initial", "must be in (0, 1]");
  need(r.lambda_final > 0 && r.lambda_final <= 1, "lambda_final", "must be in (0, 1]");
  need(r.lambda_tau >= 0 && r.lambda_tau < 1, "lambda_tau", "must be in [0, 1)");
  need(r.p_initial > 0, "p_initial", "must be > 0");
  // P is stored in float (PackedRls), its eigenvalues down to 1e-12 p_max (ClampCovariance).
  need(r.p_initial <= 1e30, "p_initial", "must be <= 1e30 (P is stored in float)");
  need(r.p_max >= 1e-20 && r.p_max <= 1e30, "p_max",
       "must be in [1e-20, 1e30] (P is stored in float)");
  const BandwidthParams& b = p.bandwidth;
  need(b.learning_rate >= 0, "learning_rate", "must be >= 0");
  need(b.gamma2 >= 0, "gamma2", "must be >= 0");
  need(b.b_min > 0, "b_min", "must be > 0");
  need(b.b_max >= b.b_min, "b_max", "must be >= b_min");
  need(p.gate.max_normal_angle_deg > 0 && p.gate.max_normal_angle_deg <= 90, "max_normal_angle_deg",
       "must be in (0, 90]");
  need(p.gate.plane_distance_bandwidths > 0, "plane_distance_bandwidths", "must be > 0");
  need(p.eps > 0 && p.eps < 1, "eps", "must be in (0, 1)");
  need(p.query_eps > 0 && p.query_eps <= p.eps, "query_eps", "must be in (0, eps]");
  need(p.search_radius_m > 0, "search_radius_m", "must be > 0");
  need(b.b_max * std::sqrt(2 * std::log(1 / p.eps)) <= p.search_radius_m, "b_max",
       "reaches beyond search_radius_m at weight eps (b_max * sqrt(2 ln(1/eps)) must be <= "
       "search_radius_m)");
  need(p.initial_bandwidth_px > 0, "initial_bandwidth_px", "must be > 0");
  need(p.initial_bandwidth_m > 0, "initial_bandwidth_m", "must be > 0");
  need(p.tau_max > 0, "tau_max", "must be > 0");
  need(p.change_ratio >= 0, "change_ratio", "must be >= 0 (0 = off)");
  need(p.robust_k >= 0 && std::isfinite(p.robust_k), "robust_k",
       "must be finite and >= 0 (0 = off)");
  need(p.change_run >= 1, "change_run", "must be >= 1");
  need(std::isfinite(p.memory_budget_mb) && p.memory_budget_mb >= 0, "memory_budget_mb",
       "must be finite and >= 0 (0 = no limit)");
  need(p.budget_prune_at > 0 && p.budget_prune_at <= 1, "budget_prune_at", "must be in (0, 1]");
  need(p.budget_prune_to > 0 && p.budget_prune_to < p.budget_prune_at, "budget_prune_to",
       "must be in (0, budget_prune_at)");
  need(p.budget_widen >= 1 && p.budget_widen <= 4, "budget_widen", "must be in [1, 4] (1 = off)");
  const double cell_lo =
      std::sqrt(2 * std::log(1 / p.query_eps) +
                p.gate.plane_distance_bandwidths * p.gate.plane_distance_bandwidths) *
      b.b_min;
  need(p.grid_cell_m == 0 || (p.grid_cell_m >= cell_lo && p.grid_cell_m <= 100 * p.search_radius_m),
       "grid_cell_m",
       "must be 0 (automatic) or within [support radius of b_min, 100 search_radius_m] = [" +
           std::to_string(cell_lo) + ", " + std::to_string(100 * p.search_radius_m) + "] m");
}

IlluminationLearner::~IlluminationLearner() = default;
IlluminationLearner::IlluminationLearner(IlluminationLearner&&) noexcept = default;
IlluminationLearner& IlluminationLearner::operator=(IlluminationLearner&&) noexcept = default;

IlluminationLearner::IlluminationLearner(const LearnerParams& p)
    : params_((Validate(p), p)),
      cos_gate_(std::cos(p.gate.max_normal_angle_deg * M_PI / 180.0)),
      // Where the weight falls to query_eps (2 ln(1/eps) bandwidths^2 in the tangent plane),
      // widened by the plane-distance gate.
      support_per_b_(
          std::sqrt(2 * std::log(1 / p.query_eps) +
                    p.gate.plane_distance_bandwidths * p.gate.plane_distance_bandwidths)),
      reach_(p.gate, p.eps) {
  scratch_ = std::make_unique<FrameScratch>();
}

double IlluminationLearner::SupportRadius(double b) const {
  return support_per_b_ * b;
}

std::pair<double, double> IlluminationLearner::GridCellRange() const {
  return {SupportRadius(params_.bandwidth.b_min), 100 * params_.search_radius_m};
}

ModelGrid& IlluminationLearner::MutableGrid() {
  if (grid_.use_count() > 1) grid_ = std::make_shared<ModelGrid>(*grid_);  // a snapshot holds it
  return *grid_;
}

float IlluminationLearner::InsertionRadius(const LocalModel& m) const {
  // A margin, so that a growing bandwidth does not re-insert the model at every step.
  return static_cast<float>(1.25 * SupportRadius(m.b));
}

size_t IlluminationLearner::CellsListing(const LocalModel& m, float inserted_radius) const {
  const double b = inserted_radius / SupportRadius(1.0);
  return grid_->DiscCells(m.x_c, m.N_c.cast<double>().normalized(),
                          b * std::sqrt(2 * std::log(1 / params_.query_eps)),
                          b * params_.gate.plane_distance_bandwidths);
}

void IlluminationLearner::Insert(uint32_t id, bool fresh) {
  LocalModel& m = store_.Write(id);
  m.inserted_radius = InsertionRadius(m);
  // The support is a disc: the Gaussian's reach in the tangent plane, the plane gate across it.
  const double b = m.inserted_radius / SupportRadius(1.0);
  MutableGrid().InsertDisc(id, m.x_c, m.N_c.cast<double>().normalized(),
                           b * std::sqrt(2 * std::log(1 / params_.query_eps)),
                           b * params_.gate.plane_distance_bandwidths, fresh);
}

void IlluminationLearner::EnsureGrid(const SampleBatch& batch) {
  if (grid_) return;
  double cell = params_.grid_cell_m;
  if (!(cell > 0)) {
    std::vector<double> b;
    for (size_t i = 0; i < batch.count; i += std::max<size_t>(1, batch.count / 1024)) {
      const Eigen::Vector3d x = batch.position_world[i].cast<double>();
      if (!x.allFinite()) continue;
      const double d = (x - batch.camera_centre_world).norm();
      b.push_back(batch.focal_px > 0 ? params_.initial_bandwidth_px * d / batch.focal_px
                                     : params_.initial_bandwidth_m);
    }
    double med = params_.initial_bandwidth_m;
    if (!b.empty()) {
      std::nth_element(b.begin(), b.begin() + b.size() / 2, b.end());
      if (std::isfinite(b[b.size() / 2]) && b[b.size() / 2] > 0) med = b[b.size() / 2];
    }
    med = std::clamp(med, params_.bandwidth.b_min, params_.bandwidth.b_max);
    cell = 3 * SupportRadius(med);
  }
  grid_ = std::make_shared<ModelGrid>(cell);
}

// LearnFrame's phases, and what may run beside what. Each phase's results are independent of the
// thread count: work is split into fixed sample blocks or into whole models, and merged in pixel
// or model order.
//   1. FindNeighbours, on all cores: for each sample, the existing models whose gated weight
//      exceeds eps. It reads the grid and the reach keys, and writes only its own block's pairs
//      and orphans (samples with no neighbour).
//   2. CreateModels, on one core, beside 3 and 4 for the models that existed: each orphan, in
//      pixel order, either pairs with a model created earlier in this frame or creates one. It
//      appends to the store (records and keys) and the grid, and reads only models it created.
//   3. BucketPairs: each model's samples, in pixel order (a counting sort, serial); it makes
//      their chunks private (a snapshot shares none of them).
//   4. ReplayModels, on all cores, one model per task: weighted RLS, change detection, bandwidth
//      step. It writes only its models' records (held by pointer) and keys.
//   2 beside 3-4 is safe because the store is reserved for every orphan first (nothing moves,
//   and the partly filled last chunk, which alone creation writes, is private), and the grid was
//   made unique before phase 1 (creation keeps pointers into its lists). The new models are then
//   bucketed and replayed (3-4 again), and the models whose support outgrew their grid entry are
//   inserted again, serially. Under a memory budget, 3 runs for the existing models before 2,
//   and the frame's buffers are reserved for what the new models may add before the budget is
//   asked how many fit (ReserveForOrphans).
LearnStats IlluminationLearner::LearnFrame(const SampleBatch& batch) {
  if (batch.count == 0) return LearnStats{batch.count};
  if (!batch.position_world || !batch.normal_world || !batch.radiance) {
    throw std::invalid_argument("LearnFrame: missing sample arrays");
  }
  if (batch.count > UINT32_MAX) throw std::invalid_argument("LearnFrame: too many samples");
  const size_t slice = params_.slice_samples > 0      ? params_.slice_samples
                       : params_.memory_budget_mb > 0 ? LearnerParams::kBudgetSliceSamples
                                                      : 0;
  if (slice == 0 || batch.count <= slice) return LearnSlice(batch);
  LearnStats total;
  total.samples = batch.count;
  for (size_t at = 0; at < batch.count; at += slice) {
    SampleBatch part = batch;
    part.position_world += at;
    part.normal_world += at;
    part.radiance += at;
    if (part.flags) part.flags += at;
    if (part.weight) part.weight += at;
    part.count = std::min(slice, batch.count - at);
    const LearnStats s = LearnSlice(part);
    total.used += s.used;
    total.rejected_flagged += s.rejected_flagged;
    total.rejected_nonfinite += s.rejected_nonfinite;
    total.created += s.created;
    total.updated_models += s.updated_models;
    total.pairs += s.pairs;
    total.pruned_redundant += s.pruned_redundant;
    total.pruned_for_budget += s.pruned_for_budget;
    total.orphans_over_budget += s.orphans_over_budget;
    total.deferred_over_budget += s.deferred_over_budget;
    total.prunes += s.prunes;
    total.prune_rounds += s.prune_rounds;
    total.neighbours_ms += s.neighbours_ms;
    total.create_ms += s.create_ms;
    total.bucket_ms += s.bucket_ms;
    total.update_ms += s.update_ms;
    total.prune_ms += s.prune_ms;
  }
  return total;
}

LearnStats IlluminationLearner::LearnSlice(const SampleBatch& batch) {
  LearnStats stats;
  stats.samples = batch.count;
  EnsureGrid(batch);
  if (!key_origin_set_) {
    for (size_t i = 0; i < batch.count; ++i) {
      if (batch.position_world[i].allFinite()) {
        key_origin_ = batch.position_world[i].cast<double>();
        key_origin_set_ = true;
        break;
      }
    }
  }
  if (!scratch_) scratch_ = std::make_unique<FrameScratch>();  // moved from
  FrameScratch& f = *scratch_;

  auto t0 = std::chrono::steady_clock::now();
  // The grid this frame inserts into, copied now if a snapshot shares it: creation keeps
  // pointers to its cell lists across insertions, which must not land in a copy made midway
  // (it then missed the models it had just created, and created more where a snapshot was held).
  MutableGrid();
  bool starved = false;
  FindNeighbours(batch, &stats, &starved);
  // Samples wait for room in the pair buffers while pruning can make it; where the buffers and
  // index leave no room for one block's first pairs, no frame would ever be learned.
  if ((stats.deferred_over_budget > 0 || starved) &&
      FixedBytes() + 4.0 * static_cast<double>(std::min(kBlock, batch.count)) * sizeof(Pair) >
          params_.memory_budget_mb * 1e6) {
    ThrowBudgetTooSmall(FixedBytes(), batch.count);
  }
  stats.neighbours_ms = MsSince(t0);
  t0 = std::chrono::steady_clock::now();

  const ReplayParams rp = ReplaySettings();
  const ReplaySamples rs{batch.position_world, batch.normal_world, batch.radiance, batch.flags,
                         batch.weight};
  const size_t first_new = store_.size();
  f.touched.clear();
  f.offset.assign(1, 0);
  f.samples.clear();
  f.new_pairs.clear();
  size_t orphans = 0;
  for (size_t b = 0; b < f.blocks; ++b) orphans += f.block_orphans[b].size();
  // Under a budget the existing models' pairs are bucketed first: the frame's buffers then hold
  // all but what the new models add, which is reserved before the budget is asked how many fit,
  // so that nothing grows past it afterwards (MemoryUse counts capacity). Without one, creation
  // runs beside the bucketing too (room_a: 1.1 ms a frame sooner).
  const bool budgeted = params_.memory_budget_mb > 0;
  size_t n_old = 0;
  auto bucket_old = [&] {
    BucketPairs(first_new, /*new_models=*/false);
    n_old = f.touched.size();
    stats.bucket_ms = MsSince(t0);
    t0 = std::chrono::steady_clock::now();
  };
  size_t considered = orphans;
  if (budgeted) {
    bucket_old();
    considered = std::min(orphans, OrphansWithinBudget());
    ReserveForOrphans(considered);
  }
  const size_t allowed = std::min(considered, ModelsWithinBudget());
  store_.Reserve(allowed);
  tbb::task_group creation;
  creation.run([&] { CreateModels(batch, first_new, allowed, considered, &stats); });
  try {
    if (!budgeted) bucket_old();
    Replay(rp, rs, 0, n_old);
  } catch (...) {
    creation.wait();
    throw;
  }
  creation.wait();
  BucketPairs(store_.size(), /*new_models=*/true);
  Replay(rp, rs, n_old, f.touched.size());
  stats.pairs = f.samples.size();
  stats.updated_models = f.touched.size();
  for (size_t k = 0; k < f.touched.size(); ++k) {
    if (f.grew[k]) Insert(f.touched[k]);
  }
  stats.update_ms = MsSince(t0);
  peak_bytes_ = std::max(peak_bytes_, MemoryBytes());
  const double budget = params_.memory_budget_mb * 1e6;
  if (budget > 0 && MemoryBytes() > params_.budget_prune_at * budget) {
    // The per-frame buffers, the index's table and the arrays' spare capacity are no model's to
    // free: where they take most of the budget (a small budget, large frames), pruning to
    // budget_prune_to would remove every model, so half of what they leave is kept.
    const double fixed = FixedBytes();
    if (fixed >= budget) ThrowBudgetTooSmall(fixed, batch.count);
    const double target =
        std::max(params_.budget_prune_to * budget, fixed + 0.5 * (budget - fixed));
    t0 = std::chrono::steady_clock::now();
    Prune(static_cast<size_t>(target), &stats);
    ++stats.prunes;
    stats.prune_ms = MsSince(t0);
    // Models removed for room, not as redundant: the budget cannot hold the surface at this
    // density, so what is created from now on is coarser.
    if (stats.pruned_for_budget > 0) creation_scale_ *= params_.budget_widen;
  }
  ++version_;
  return stats;
}

double IlluminationLearner::FixedBytes() const {
  const double held = static_cast<double>(MemoryBytes());
  return std::max(0.0,
                  held - static_cast<double>(store_.size()) * static_cast<double>(BytesPerModel()));
}

void IlluminationLearner::ThrowBudgetTooSmall(double fixed_bytes, size_t slice_samples) const {
  throw std::runtime_error(
      "memory_budget_mb: " + std::to_string(params_.memory_budget_mb) +
      " MB cannot hold learning's per-frame buffers and index (" +
      std::to_string(fixed_bytes / 1e6) + " MB for slices of up to " +
      std::to_string(slice_samples) +
      " samples), let alone models: give a larger budget or learn fewer pixels a frame");
}

size_t IlluminationLearner::OrphansWithinBudget() const {
  // At most half of what is left goes to the orphans' buffers, the rest to their models. Each
  // orphan is costed as if none of the buffers had room for it already.
  constexpr size_t kPerOrphan = sizeof(void*) +
                                kNewPairsPerOrphan * (sizeof(Pair) + sizeof(uint32_t)) +
                                2 * sizeof(uint32_t) + sizeof(LocalModel*) + 1 + sizeof(int32_t);
  const double budget = params_.memory_budget_mb * 1e6;
  const double now = static_cast<double>(MemoryBytes());
  return now >= budget ? 0 : static_cast<size_t>((budget - now) / 2 / kPerOrphan);
}

void IlluminationLearner::ReserveForOrphans(size_t orphans) {
  FrameScratch& f = *scratch_;
  auto exactly = [](auto& v, size_t n) {
    if (v.capacity() < n) v.reserve(n);
  };
  const size_t models = f.touched.size() + orphans;
  exactly(f.touched, models);
  exactly(f.records, models);
  exactly(f.grew, models);
  exactly(f.offset, models + 1);
  exactly(f.orphan_lists, orphans);
  // An orphan pairs with each model this frame created that covers it: 1.34 to 1.48 an orphan
  // over room_a, room_c and two sim sequences, at most 1.70 in a slice of over 1000 orphans
  // (room_c). Past kNewPairsPerOrphan, CreateModels leaves orphans for a later frame, as it
  // does past the models' room.
  exactly(f.new_pairs, kNewPairsPerOrphan * orphans);
  exactly(f.samples, f.samples.size() + kNewPairsPerOrphan * orphans);
  exactly(slot_, store_.size() + orphans);
}

size_t IlluminationLearner::BytesPerModel() const {
  // A record, a key and a slot, and the model's share of the index (a fresh model's entries
  // are not known before it is inserted: the mean so far, with a margin).
  const size_t fixed = sizeof(LocalModel) + sizeof(ReachKey) + sizeof(int32_t);
  const size_t index = grid_ && store_.size() > 0 ? grid_->MemoryBytes() / store_.size() : 64;
  return fixed + index + index / 4;
}

size_t IlluminationLearner::ModelsWithinBudget() const {
  const double budget = params_.memory_budget_mb * 1e6;
  if (!(budget > 0)) return SIZE_MAX;
  const double now = static_cast<double>(MemoryBytes());
  return now >= budget ? 0 : static_cast<size_t>((budget - now) / BytesPerModel());
}

void IlluminationLearner::Prune(size_t target_bytes, LearnStats* stats) {
  // Each round removes models no two of which cover each other's centre, then recomputes the
  // costs on what is left: a model made redundant by a neighbour is not redundant once that
  // neighbour is gone. A round is sized by the bytes a removal freed last (within [1/2, 1] of
  // BytesPerModel: one round's measure can be thrown by the index's new cell size), measured
  // apart for a renumbered and a rebuilt index (a rebuild also frees what the lists held beyond
  // their survivors, often more than BytesPerModel a removal), and aimed an eighth past the
  // target, so that a measure that errs by as much needs no second round. A shortfall within an
  // eighth of what the prune set out to free is left to the next prune: another round would
  // cost a RemovalCosts over every model.
  const size_t first = MemoryBytes();
  for (int round = 0; round < 16 && store_.size() > 0; ++round) {
    const size_t now = MemoryBytes();
    if (now <= target_bytes || (round > 0 && now - target_bytes <= (first - target_bytes) / 8))
      break;
    const bool rebuild = IndexIsLoose();
    const double full = static_cast<double>(BytesPerModel());
    const double freed = freed_per_removal_[rebuild];
    const double per_model = freed > 0 ? std::clamp(freed, 0.5 * full, full) : full;
    const size_t count =
        static_cast<size_t>(1.125 * static_cast<double>(now - target_bytes) / per_model) + 1;
    // Released before the removals write in place, which would clone every chunk it shares.
    const std::vector<RemovalCost> costs = RemovalCosts(*Snapshot());
    const std::vector<uint32_t> picked =
        PickRemovals(store_, *grid_, params_.gate, params_.query_eps, costs, count);
    if (picked.empty()) break;
    ++stats->prune_rounds;
    for (uint32_t id : picked) {
      ++(costs[id].redundant ? stats->pruned_redundant : stats->pruned_for_budget);
    }
    const bool rebuilt = Remove(picked,
                                Absorptions(store_, *grid_, params_.gate, params_.query_eps,
                                            ReplaySettings().b_cap, picked),
                                rebuild);
    const size_t after = MemoryBytes();
    if (after < now) {
      freed_per_removal_[rebuilt] =
          static_cast<double>(now - after) / static_cast<double>(picked.size());
    }
  }
}

bool IlluminationLearner::IndexIsLoose() const {
  // Renumbering keeps each model listed where its support once reached: where bandwidths have
  // shrunk since, the index lists it in more cells than a rebuild would, memory the budget could
  // give to models. Past a tenth more entries than a rebuild would make, it is rebuilt.
  const size_t fresh = tbb::parallel_reduce(
      tbb::blocked_range<size_t>(0, store_.size(), 4096), size_t{0},
      [&](const auto& r, size_t sum) {
        for (size_t i = r.begin(); i != r.end(); ++i) {
          sum += CellsListing(store_[i], InsertionRadius(store_[i]));
        }
        return sum;
      },
      std::plus<>());
  return static_cast<double>(grid_->entries()) > 1.1 * static_cast<double>(fresh);
}

bool IlluminationLearner::Remove(const std::vector<uint32_t>& picked,
                                 const std::vector<Absorption>& grown, bool rebuild) {
  for (const Absorption& a : grown) {
    store_.Own(a.id);
    store_.Write(a.id).b = a.b;
  }
  // Absorbing models grow: the index takes cells of three supports of the median bandwidth (as
  // the first frame's were chosen), never smaller than before, so that a grown model is not
  // listed in tens of cells. Where that changes the cells, the index is rebuilt.
  const size_t n = store_.size();
  std::vector<uint32_t> new_id(n, 0);
  for (uint32_t id : picked) new_id[id] = ModelGrid::kRemoved;
  std::vector<float> b;
  b.reserve(n - picked.size());
  for (size_t i = 0; i < n; ++i) {
    if (new_id[i] != ModelGrid::kRemoved) b.push_back(store_[i].b);
  }
  double cell = grid_->cell_m();
  if (!b.empty()) {
    std::nth_element(b.begin(), b.begin() + b.size() / 2, b.end());
    cell = std::clamp(3 * SupportRadius(b[b.size() / 2]), cell, GridCellRange().second);
  }
  if (rebuild || cell != grid_->cell_m()) {
    std::vector<LocalModel> kept;
    kept.reserve(n - picked.size());
    for (size_t i = 0; i < n; ++i) {
      if (new_id[i] != ModelGrid::kRemoved) kept.push_back(store_[i]);
    }
    Restore(std::move(kept), cell);
    return true;
  }
  // Otherwise the kept models move down over the removed ones, in id order, and the index's
  // lists are renumbered: a rebuild allocated every chunk and list anew, most of a prune's time
  // in a guest where each fresh page costs a fault (room_a at 60 MB: 50 to 145 ms a round, and
  // copying the kept models out 6 to 92 ms more).
  uint32_t w = 0;
  for (size_t i = 0; i < n; ++i) {
    if (new_id[i] == ModelGrid::kRemoved) continue;
    if (w != i) {
      store_.Own(w);
      store_.Write(w) = store_[i];
      store_.WriteKey(w) = store_.key(i);
    }
    new_id[i] = w++;
  }
  store_.Truncate(w);
  slot_ = {};  // per frame, sized by the models: its capacity would be counted against the budget
  MutableGrid().Renumber(new_id);
  for (const Absorption& a : grown) {
    const uint32_t id = new_id[a.id];
    store_.WriteKey(id) = reach_.Key(store_[id], key_origin_, params_.search_radius_m);
    if (SupportRadius(store_[id].b) > store_[id].inserted_radius) Insert(id);
  }
  ++version_;
  return false;
}

void IlluminationLearner::FindNeighbours(const SampleBatch& batch, LearnStats* stats,
                                         bool* starved) {
  FrameScratch& f = *scratch_;
  f.blocks = (batch.count + kBlock - 1) / kBlock;
  const size_t blocks = f.blocks;
  auto& block_pairs = f.block_pairs;
  auto& block_orphans = f.block_orphans;
  block_pairs.resize(std::max(blocks, block_pairs.size()));
  block_orphans.resize(std::max(blocks, block_orphans.size()));
  std::vector<size_t> block_flagged(blocks, 0), block_nonfinite(blocks, 0);
  std::vector<size_t> block_deferred(blocks, 0);
  std::vector<uint8_t> block_starved(blocks, 0);  // no room for its first pairs
  const ModelGrid& grid = *grid_;
  const KeyTable keys = store_.keys();
  // Under a memory budget, a block's buffers grow only into their share of half of what the
  // budget has left (the rest is the new models'): their growth, doubling as widened models
  // overlap more samples, took a learner past its budget between prunes. A sample whose pairs
  // find no room waits for a later frame, as an orphan past the budget does.
  size_t grow_pairs = SIZE_MAX;
  if (params_.memory_budget_mb > 0) {
    const double left = params_.memory_budget_mb * 1e6 - static_cast<double>(MemoryBytes());
    grow_pairs =
        left > 0 ? static_cast<size_t>(left / 2 / static_cast<double>(blocks)) / sizeof(Pair) : 0;
  }
  // Eight candidates at a time where the CPU has AVX2 (room_a: the neighbour pass 9.2 -> 7.8 ms).
  const ExceedingPairsFn exceeding = BestExceedingPairs();
  tbb::parallel_for(size_t{0}, blocks, [&](size_t blk) {
    const size_t begin = blk * kBlock, end = std::min(batch.count, begin + kBlock);
    auto& pairs = block_pairs[blk];
    auto& orphans = block_orphans[blk];
    const size_t cap = grow_pairs == SIZE_MAX ? SIZE_MAX : pairs.capacity() + grow_pairs;
    // Room for n pairs (doubling, within cap); false where there is none.
    auto make_room = [&](size_t n) {
      if (n <= pairs.size()) return true;
      if (n > pairs.capacity()) {
        const size_t doubled = std::max(n, 2 * pairs.capacity());
        const size_t want = doubled <= cap ? doubled : n;
        if (want > cap) return false;
        pairs.reserve(want);
      }
      pairs.resize(pairs.capacity());
      return true;
    };
    // Written through a count, with room for a whole candidate list's pairs kept ahead of it,
    // and cut to the count at the end (room_a: small copies into the vector were 5 % of the
    // learner's time).
    size_t np = 0;
    if (!make_room(4 * (end - begin))) {
      make_room(pairs.capacity());
      block_starved[blk] = 1;
    }
    orphans.clear();
    orphans.reserve(end - begin);  // once, at the first frames: never a growth near the budget
    // Pass 1: each valid sample's candidate list. The lookups are independent of each other,
    // so the core overlaps their cache misses; interleaved with pass 2's work, each stalled it
    // (room_a: the hash table's misses were a third of the neighbour pass).
    const std::vector<uint32_t>* lists[kBlock];
    static const std::vector<uint32_t> kNoCandidates;
    {
      ModelGrid::Cell cell;
      const std::vector<uint32_t>* cand = nullptr;
      // The rows of a block revisit the cells of the row above: a small direct-mapped cache of
      // cells saves some hash-table lookups (room_a: one cell change every three samples).
      struct Cached {
        ModelGrid::Cell cell;
        const std::vector<uint32_t>* list = nullptr;
      };
      Cached cache[kCellCache];
      for (size_t i = begin; i < end; ++i) {
        lists[i - begin] = nullptr;  // not learned from
        if (batch.flags && (batch.flags[i] & core::kSampleRejectMask)) {
          ++block_flagged[blk];
          continue;
        }
        const Eigen::Vector3f& nf = batch.normal_world[i];
        if (!batch.position_world[i].allFinite() || !nf.allFinite() ||
            !batch.radiance[i].allFinite() || std::abs(nf.squaredNorm() - 1.0f) > 1e-3f) {
          ++block_nonfinite[blk];
          continue;
        }
        // Neighbouring pixels mostly fall in the same cell: look it up once for a run of them.
        const ModelGrid::Cell c = grid.CellOf(batch.position_world[i].cast<double>());
        if (!(c == cell)) {
          cell = c;
          Cached& e = cache[(static_cast<uint64_t>(c.ix) * 73856093u ^
                             static_cast<uint64_t>(c.iy) * 19349663u ^
                             static_cast<uint64_t>(c.iz) * 83492791u) &
                            (kCellCache - 1)];
          if (!(e.cell == c)) e = {c, grid.Candidates(c)};
          cand = e.list ? e.list : &kNoCandidates;
        }
        lists[i - begin] = cand;
      }
    }
    // Pass 2: weigh them.
    ReachLanes lanes;
    for (size_t i = begin; i < end; ++i) {
      const std::vector<uint32_t>* cand = lists[i - begin];
      if (!cand) continue;
      const Eigen::Vector3f& nf = batch.normal_world[i];
      const Eigen::Vector3f x_rel =
          (batch.position_world[i].cast<double>() - key_origin_).cast<float>();
      const size_t room = cand->size() + kExceedingPairsSlack;
      if (!make_room(np + room)) {
        ++block_deferred[blk];
        continue;
      }
      const size_t no = exceeding(cand->data(), cand->size(), keys, reach_, x_rel, nf,
                                  static_cast<uint32_t>(i), pairs.data() + np, &lanes);
      np += no;
      if (no == 0) orphans.push_back(static_cast<uint32_t>(i));
    }
    pairs.resize(np);
  });
  for (size_t b = 0; b < blocks; ++b) {
    stats->rejected_flagged += block_flagged[b];
    stats->rejected_nonfinite += block_nonfinite[b];
    stats->deferred_over_budget += block_deferred[b];
    *starved |= block_starved[b] != 0;
  }
  total_nonfinite_ += stats->rejected_nonfinite;
  stats->used = batch.count - stats->rejected_flagged - stats->rejected_nonfinite -
                stats->deferred_over_budget;
}

ReplayParams IlluminationLearner::ReplaySettings() const {
  // The grid was sized for the bandwidths of the first frame; a model may reach at most
  // kMaxCellReach cells beyond its own (with the default cells, 6.4 times the first frame's
  // median bandwidth), which bounds both insertion work and query fan-in (a millimetre-scale room
  // must not let b grow to the absolute b_max).
  constexpr double kMaxCellReach = 8.0 / 3.0;
  ReplayParams rp;
  rp.rls = params_.rls;
  rp.bandwidth = params_.bandwidth;
  rp.gate = params_.gate;
  rp.cos_gate = cos_gate_;
  rp.change_ratio = params_.change_ratio;
  rp.robust_k = params_.robust_k;
  rp.change_run = params_.change_run;
  rp.b_cap = std::min(params_.bandwidth.b_max,
                      kMaxCellReach * grid_->cell_m() / (1.25 * SupportRadius(1.0)));
  rp.golden_stride = params_.shuffle_samples;
  return rp;
}

void IlluminationLearner::CreateModels(const SampleBatch& batch, size_t first_new, size_t allowed,
                                       size_t considered, LearnStats* stats) {
  FrameScratch& f = *scratch_;
  const auto tc = std::chrono::steady_clock::now();
  // The orphans' candidate lists, all looked up before any is weighed, so that the lookups'
  // cache misses overlap (as in the neighbour pass). Cells are nodes of the grid's table, so a
  // list stays where it is while this phase inserts (and is read afresh, grown); a cell that
  // did not exist is looked up again when its orphan is reached.
  auto& lists = f.orphan_lists;
  lists.clear();
  {
    ModelGrid::Cell cell;
    const std::vector<uint32_t>* cand = nullptr;
    for (size_t b = 0; b < f.blocks; ++b) {
      for (uint32_t i : f.block_orphans[b]) {
        if (lists.size() == considered) break;
        const ModelGrid::Cell c = grid_->CellOf(batch.position_world[i].cast<double>());
        if (!(c == cell)) {
          cell = c;
          cand = grid_->Candidates(c);
        }
        lists.push_back(cand);
      }
    }
  }
  const double b_cap = ReplaySettings().b_cap;
  const bool budgeted = params_.memory_budget_mb > 0;
  const size_t pair_room = f.new_pairs.capacity();
  // Valid throughout: the store was reserved for every model this phase adds.
  const KeyTable keys = store_.keys();
  const ExceedingPairsFn exceeding = BestExceedingPairs();
  ReachLanes lanes;
  size_t j = 0;
  for (size_t b = 0; b < f.blocks; ++b) {
    for (uint32_t i : f.block_orphans[b]) {
      if (j == considered) {  // left for a later frame: the budget holds no buffers for it
        ++stats->orphans_over_budget;
        continue;
      }
      const Eigen::Vector3d x = batch.position_world[i].cast<double>();
      const Eigen::Vector3f& nf = batch.normal_world[i];
      const Eigen::Vector3f x_rel = (x - key_origin_).cast<float>();
      const std::vector<uint32_t>* cand = lists[j++];
      if (!cand) cand = grid_->Candidates(grid_->CellOf(x));
      bool found = false, full = false;
      const size_t pairs_before = f.new_pairs.size();
      if (cand) {
        // This phase only appends new models to the lists, so they are each list's suffix:
        // read it from the back (room_a: ~59k orphans a frame, each once scanned ~15 ids).
        const uint32_t* ids = cand->data();
        size_t k0 = cand->size();
        while (k0 > 0 && ids[k0 - 1] >= first_new) --k0;
        const size_t nk = cand->size() - k0;
        // Eight at a time where there is room for the kernel's whole-vector stores (within
        // what ReserveForOrphans set aside, under a budget); the same pairs either way.
        if (!budgeted || pairs_before + nk + kExceedingPairsSlack <= pair_room) {
          f.new_pairs.resize(pairs_before + nk + kExceedingPairsSlack);
          const size_t no = exceeding(ids + k0, nk, keys, reach_, x_rel, nf, i,
                                      f.new_pairs.data() + pairs_before, &lanes);
          f.new_pairs.resize(pairs_before + no);
          found = no > 0;
          k0 = cand->size();
        }
        for (size_t k = k0; k < cand->size(); ++k) {
          const uint32_t id = ids[k];
          const ReachKey& key = keys[id];
          if (reach_.MayReach(key, x_rel) && reach_.Exceeds(key, x_rel, nf)) {
            // Under a budget, within what ReserveForOrphans set aside: never grown.
            if (budgeted && f.new_pairs.size() == pair_room) {
              full = true;
              break;
            }
            f.new_pairs.push_back({id, i});
            found = true;
          }
        }
      }
      if (full) {
        f.new_pairs.resize(pairs_before);
        ++stats->orphans_over_budget;
        continue;
      }
      if (found) continue;
      if (stats->created >= allowed || (budgeted && f.new_pairs.size() == pair_room)) {
        ++stats->orphans_over_budget;
        continue;
      }
      const double dist = (x - batch.camera_centre_world).norm();
      double b0 = batch.focal_px > 0 ? params_.initial_bandwidth_px * dist / batch.focal_px
                                     : params_.initial_bandwidth_m;
      if (!std::isfinite(b0)) b0 = params_.initial_bandwidth_m;
      b0 = std::clamp(b0, params_.bandwidth.b_min, params_.bandwidth.b_max);
      if (creation_scale_ > 1) b0 = std::max(b0, std::min(b0 * creation_scale_, b_cap));
      const LocalModel m = MakeModel(x, nf.normalized(), b0, params_.rls);
      const uint32_t id = store_.Add(m, reach_.Key(m, key_origin_, params_.search_radius_m));
      Insert(id, /*fresh=*/true);
      lanes.ids = nullptr;  // the lists it grew may have moved, and another taken their place
      f.new_pairs.push_back({id, i});
      ++stats->created;
    }
  }
  stats->create_ms = MsSince(tc);
}

void IlluminationLearner::BucketPairs(size_t n_models, bool new_models) {
  // Models in the order of their first sample's pixel: neighbouring models share pixels, so in
  // this order a model's samples are mostly still in cache from the one before (in id order,
  // each model of a later frame fetched its pixels afresh). `from` .. the end of `touched` are
  // the models this call adds.
  FrameScratch& f = *scratch_;
  auto for_each_pair = [&](auto&& fn) {
    if (new_models) {
      for (const Pair& p : f.new_pairs) fn(p);
    } else {
      for (size_t b = 0; b < f.blocks; ++b) {
        for (const Pair& p : f.block_pairs[b]) fn(p);
      }
    }
  };
  slot_.resize(n_models, 0);  // zero for every model; first counts, then fill positions
  auto& count = slot_;
  auto& touched = f.touched;
  auto& offset = f.offset;
  const size_t from = touched.size();
  for_each_pair([&](const Pair& p) {
    if (count[p.model]++ == 0) touched.push_back(p.model);
  });
  for (size_t k = from; k < touched.size(); ++k) {
    const uint32_t id = touched[k];
    offset.push_back(offset.back() + static_cast<uint32_t>(count[id]));
    count[id] = static_cast<int32_t>(offset[k]);
  }
  f.samples.resize(offset.back());
  for_each_pair([&](const Pair& p) { f.samples[count[p.model]++] = p.sample; });
  for (size_t k = from; k < touched.size(); ++k) {
    count[touched[k]] = 0;
    store_.Own(touched[k]);
  }
  f.records.resize(touched.size());
  for (size_t k = from; k < touched.size(); ++k) f.records[k] = &store_.Write(touched[k]);
  f.grew.resize(touched.size(), 0);
  std::fill(f.grew.begin() + from, f.grew.end(), 0);
}

void IlluminationLearner::Replay(const ReplayParams& rp, const ReplaySamples& rs, size_t from,
                                 size_t to) {
  // Each model replays its samples in a golden-ratio stride through its pixel-ordered list, a
  // fixed permutation: pixel order is a raster sweep across the model, so its a-priori errors
  // would grow with the sweep rather than with distance from the centre and bias the bandwidth
  // gradient, while the stride spreads even the first few samples over the whole support (and
  // costs no sort).
  FrameScratch& f = *scratch_;
  tbb::parallel_for(tbb::blocked_range<size_t>(from, to, 256),
                    [&](const tbb::blocked_range<size_t>& range) {
                      ReplayModels(rp, rs, f.records.data(), f.samples.data(), f.offset.data(),
                                   range.begin(), range.end());
                      for (size_t k = range.begin(); k != range.end(); ++k) {
                        store_.WriteKey(f.touched[k]) =
                            reach_.Key(*f.records[k], key_origin_, params_.search_radius_m);
                        if (SupportRadius(f.records[k]->b) > f.records[k]->inserted_radius)
                          f.grew[k] = 1;
                      }
                    });
}

std::shared_ptr<const IlluminationField> IlluminationLearner::Snapshot() {
  QueryParams q{params_.gate, params_.query_eps};
  const ChunkKeys keys{key_origin_, params_.eps};
  return std::make_shared<const IlluminationField>(store_.Share(), store_.size(), grid_, q,
                                                   version_, key_origin_set_ ? &keys : nullptr);
}

bool IlluminationLearner::Query(const Eigen::Vector3d& x, const Eigen::Vector3f& n,
                                Eigen::Vector3d* L) const {
  if (!grid_) return false;
  IlluminationField view(store_.Share(), store_.size(), grid_,
                         QueryParams{params_.gate, params_.query_eps}, version_);
  return view.QueryD(x, n, L) > 0;
}

bool IlluminationLearner::Saturated(size_t i) const {
  return store_[i].Saturated(params_.tau_max);
}

IlluminationLearner::Memory IlluminationLearner::MemoryUse() const {
  Memory m;
  m.records = store_.size() * sizeof(LocalModel);
  m.index = grid_ ? grid_->MemoryBytes() : 0;
  m.keys = slot_.capacity() * sizeof(int32_t) + store_.KeyBytes();
  m.scratch = scratch_ ? scratch_->Bytes() : 0;
  return m;
}

size_t IlluminationLearner::MemoryBytes() const {
  const Memory m = MemoryUse();
  return m.records + m.index + m.keys + m.scratch;
}

void IlluminationLearner::Restore(std::vector<LocalModel> models, double grid_cell_m) {
  store_ = ModelStore();
  grid_ = std::make_shared<ModelGrid>(grid_cell_m);
  slot_ = {};  // capacities too: MemoryBytes counts them
  key_origin_set_ = !models.empty();
  if (key_origin_set_) key_origin_ = models.front().x_c;
  for (auto& m : models) {
    const uint32_t id = store_.Add(m, reach_.Key(m, key_origin_, params_.search_radius_m));
    Insert(id, /*fresh=*/true);
  }
  ++version_;
}

}  // namespace relume::illum
