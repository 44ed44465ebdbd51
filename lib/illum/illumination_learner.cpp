#include "lib/illum/illumination_learner.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numeric>
#include <stdexcept>

#include <tbb/parallel_for.h>

#include "lib/geometry/sample_flags.h"

namespace relume::illum {

namespace {
constexpr size_t kBlock = 2048;  // fixed sample blocks: the partition never depends on threads

double MsSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

// The largest stride below n / phi that is coprime to n: j -> j * stride mod n visits every
// index once, each step jumping about 0.618 of the list.
uint32_t ReplayStride(uint32_t n) {
  if (n < 3) return 1;
  uint32_t s = static_cast<uint32_t>(n * 0.6180339887498949);
  while (s > 1 && std::gcd(s, n) != 1) --s;
  return std::max<uint32_t>(s, 1);
}

struct Pair {
  uint32_t model;
  uint32_t sample;
};
}  // namespace

IlluminationLearner::IlluminationLearner(const LearnerParams& p)
    : params_(p),
      cos_gate_(std::cos(p.gate.max_normal_angle_deg * M_PI / 180.0)),
      // Where the weight falls to query_eps (2 ln(1/eps) bandwidths^2 in the tangent plane),
      // widened by the plane-distance gate.
      support_per_b_(
          std::sqrt(2 * std::log(1 / p.query_eps) +
                    p.gate.plane_distance_bandwidths * p.gate.plane_distance_bandwidths)) {
  if (!(p.eps > 0 && p.eps < 1)) throw std::invalid_argument("eps must be in (0, 1)");
  if (!(p.query_eps > 0 && p.query_eps <= p.eps))
    throw std::invalid_argument("query_eps must be in (0, eps]");
  if (!(p.search_radius_m > 0)) throw std::invalid_argument("search_radius_m must be > 0");
  if (!(p.bandwidth.b_min > 0) || !(p.bandwidth.b_max >= p.bandwidth.b_min)) {
    throw std::invalid_argument("need 0 < b_min <= b_max");
  }
  if (params_.bandwidth.b_max * std::sqrt(2 * std::log(1 / p.eps)) > p.search_radius_m) {
    throw std::invalid_argument("b_max reaches beyond the search radius at weight eps");
  }
  if (!(p.initial_bandwidth_px > 0) || !(p.initial_bandwidth_m > 0)) {
    throw std::invalid_argument("initial bandwidths must be > 0");
  }
}

double IlluminationLearner::SupportRadius(double b) const {
  return support_per_b_ * b;
}

ModelGrid& IlluminationLearner::MutableGrid() {
  if (grid_.use_count() > 1) grid_ = std::make_shared<ModelGrid>(*grid_);  // a snapshot holds it
  return *grid_;
}

IlluminationLearner::ReachKey IlluminationLearner::MakeKey(const LocalModel& m) const {
  const Eigen::Vector3d c = m.x_c - key_origin_;
  // Rounding both points to float moves their difference by at most ~2e-7 of the coordinates'
  // magnitude (the sample lies within the search radius of the centre); the reach grows by more.
  const double pad = 5e-7 * (c.cwiseAbs().maxCoeff() + params_.search_radius_m);
  const double r = SupportRadius(m.b) * (1 + 1e-5) + pad;
  return {static_cast<float>(c.x()), static_cast<float>(c.y()), static_cast<float>(c.z()),
          static_cast<float>(r * r)};
}

void IlluminationLearner::Insert(uint32_t id, bool fresh) {
  LocalModel& m = store_.Write(id);
  // A margin, so that a growing bandwidth does not re-insert the model at every step.
  m.inserted_radius = static_cast<float>(1.25 * SupportRadius(m.b));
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

LearnStats IlluminationLearner::LearnFrame(const SampleBatch& batch) {
  LearnStats stats;
  stats.samples = batch.count;
  if (batch.count == 0) return stats;
  if (!batch.position_world || !batch.normal_world || !batch.radiance) {
    throw std::invalid_argument("LearnFrame: missing sample arrays");
  }
  if (batch.count > UINT32_MAX) throw std::invalid_argument("LearnFrame: too many samples");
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
  const double eps = params_.eps;

  // 1. Neighbours among the models that exist at the start of the frame.
  auto t0 = std::chrono::steady_clock::now();
  const size_t blocks = (batch.count + kBlock - 1) / kBlock;
  std::vector<std::vector<Pair>> block_pairs(blocks);
  std::vector<std::vector<uint32_t>> block_orphans(blocks);
  std::vector<size_t> block_flagged(blocks, 0), block_nonfinite(blocks, 0);
  const ModelGrid& grid = *grid_;
  tbb::parallel_for(size_t{0}, blocks, [&](size_t blk) {
    const size_t begin = blk * kBlock, end = std::min(batch.count, begin + kBlock);
    auto& pairs = block_pairs[blk];
    pairs.reserve(4 * (end - begin));
    ModelGrid::Cell cell;
    const std::vector<uint32_t>* cand = nullptr;
    for (size_t i = begin; i < end; ++i) {
      if (batch.flags && (batch.flags[i] & geometry::kSampleRejectMask)) {
        ++block_flagged[blk];
        continue;
      }
      const Eigen::Vector3f& nf = batch.normal_world[i];
      if (!batch.position_world[i].allFinite() || !nf.allFinite() ||
          !batch.radiance[i].allFinite() || std::abs(nf.squaredNorm() - 1.0f) > 1e-3f) {
        ++block_nonfinite[blk];
        continue;
      }
      const Eigen::Vector3d x = batch.position_world[i].cast<double>();
      const Eigen::Vector3f x_rel = (x - key_origin_).cast<float>();
      // Neighbouring pixels mostly fall in the same cell: look it up once for a run of them.
      const ModelGrid::Cell c = grid.CellOf(x);
      if (!(c == cell)) {
        cell = c;
        cand = grid.Candidates(c);
      }
      bool found = false;
      if (cand) {
        for (uint32_t id : *cand) {
          if (!MayReach(keys_[id], x_rel)) continue;
          if (store_[id].Weight(x, nf, params_.gate, cos_gate_) > eps) {
            pairs.push_back({id, static_cast<uint32_t>(i)});
            found = true;
          }
        }
      }
      if (!found) block_orphans[blk].push_back(static_cast<uint32_t>(i));
    }
  });
  for (size_t b = 0; b < blocks; ++b) {
    stats.rejected_flagged += block_flagged[b];
    stats.rejected_nonfinite += block_nonfinite[b];
  }
  total_nonfinite_ += stats.rejected_nonfinite;
  stats.used = batch.count - stats.rejected_flagged - stats.rejected_nonfinite;

  stats.neighbours_ms = MsSince(t0);
  t0 = std::chrono::steady_clock::now();

  // 2. Creation, in pixel order, against the models created so far in this frame.
  const size_t first_new = store_.size();
  std::vector<Pair> new_pairs;
  ModelGrid::Cell cell;
  const std::vector<uint32_t>* cand = nullptr;
  for (size_t b = 0; b < blocks; ++b) {
    for (uint32_t i : block_orphans[b]) {
      const Eigen::Vector3d x = batch.position_world[i].cast<double>();
      const Eigen::Vector3f& nf = batch.normal_world[i];
      const Eigen::Vector3f x_rel = (x - key_origin_).cast<float>();
      const ModelGrid::Cell c = grid_->CellOf(x);
      if (!(c == cell)) {
        cell = c;
        cand = grid_->Candidates(c);
      }
      bool found = false;
      if (cand) {
        for (uint32_t id : *cand) {
          if (id >= first_new && MayReach(keys_[id], x_rel) &&
              store_[id].Weight(x, nf, params_.gate, cos_gate_) > eps) {
            new_pairs.push_back({id, i});
            found = true;
          }
        }
      }
      if (found) continue;
      const double dist = (x - batch.camera_centre_world).norm();
      double b0 = batch.focal_px > 0 ? params_.initial_bandwidth_px * dist / batch.focal_px
                                     : params_.initial_bandwidth_m;
      if (!std::isfinite(b0)) b0 = params_.initial_bandwidth_m;
      b0 = std::clamp(b0, params_.bandwidth.b_min, params_.bandwidth.b_max);
      const uint32_t id = store_.Add(MakeModel(x, nf.normalized(), b0, params_.rls));
      keys_.push_back(MakeKey(store_[id]));
      Insert(id, /*fresh=*/true);
      // A cached list stays valid (cells are nodes; the list may have grown, and is read
      // afresh); a cell cached as empty may now exist.
      if (!cand) cell = ModelGrid::Cell{};
      new_pairs.push_back({id, i});
      ++stats.created;
    }
  }

  stats.create_ms = MsSince(t0);
  t0 = std::chrono::steady_clock::now();

  // 3. Bucket the pairs by model, each model's samples in pixel order (a counting sort, serial:
  // atomics measured slower on two cores, and pixel order keeps the result deterministic).
  const size_t n_models = store_.size();
  slot_.assign(n_models, 0);  // first the count per model, then its fill position
  auto& count = slot_;
  for (const auto& v : block_pairs) {
    for (const Pair& p : v) ++count[p.model];
  }
  for (const Pair& p : new_pairs) ++count[p.model];
  std::vector<uint32_t> touched;  // in id order
  std::vector<uint32_t> offset{0};
  for (uint32_t id = 0; id < n_models; ++id) {
    if (count[id] == 0) continue;
    touched.push_back(id);
    offset.push_back(offset.back() + static_cast<uint32_t>(count[id]));
    count[id] = static_cast<int32_t>(offset[offset.size() - 2]);
  }
  std::vector<uint32_t> samples(offset.back());
  for (const auto& v : block_pairs) {
    for (const Pair& p : v) samples[count[p.model]++] = p.sample;
  }
  for (const Pair& p : new_pairs) samples[count[p.model]++] = p.sample;
  stats.pairs = samples.size();
  stats.updated_models = touched.size();
  for (uint32_t id : touched) store_.Own(id);
  stats.bucket_ms = MsSince(t0);
  t0 = std::chrono::steady_clock::now();

  // 4. Updates: models are independent, so they run on all cores. Each replays its samples in a
  // golden-ratio stride through its pixel-ordered list, a fixed permutation: pixel order is a
  // raster sweep across the model, so its a-priori errors would grow with the sweep rather than
  // with distance from the centre and bias the bandwidth gradient, while the stride spreads even
  // the first few samples over the whole support (and costs no sort).
  std::vector<uint8_t> grew(touched.size(), 0);
  // The grid was sized for the bandwidths of the first frame; a model may reach at most
  // kMaxCellReach cells beyond its own (with the default cells, 6.4 times the first frame's
  // median bandwidth), which bounds both insertion work and query fan-in (a millimetre-scale
  // room must not let b grow to the absolute b_max).
  constexpr double kMaxCellReach = 8.0 / 3.0;
  const double b_cap = std::min(params_.bandwidth.b_max,
                                kMaxCellReach * grid_->cell_m() / (1.25 * SupportRadius(1.0)));
  tbb::parallel_for(size_t{0}, touched.size(), [&](size_t k) {
    LocalModel& m = store_.Write(touched[k]);
    RlsState rls = m.rls.Unpack();
    const uint32_t n = offset[k + 1] - offset[k];
    const uint32_t stride = params_.shuffle_samples ? ReplayStride(n) : 1;
    for (uint32_t j = 0, r = 0; j < n; ++j, r = r + stride >= n ? r + stride - n : r + stride) {
      const uint32_t i = samples[offset[k] + r];
      const Eigen::Vector3d x = batch.position_world[i].cast<double>();
      Eigen::Vector2d xbar;
      const double w = m.Weight(x, batch.normal_world[i], params_.gate, cos_gate_, &xbar);
      if (w < params_.rls.min_weight) continue;
      const Eigen::Vector3d y = batch.radiance[i].cast<double>();
      RlsStep step;
      if (!RlsUpdate(&rls, Eigen::Vector3d(1.0, xbar.x(), xbar.y()), y, w, params_.rls, &step))
        continue;
      const Eigen::Vector3d& e = step.e;
      const double lambda_eff = step.lambda_eff;
      // A surprise: an a-priori error far above the model's error level. It is not noise the
      // model knows, so it neither moves b nor the error level it is judged against (else the
      // level would catch up within a dozen samples, before a run could complete, and the
      // large errors of a light change would read as detail and shrink b).
      const bool surprise =
          params_.change_ratio > 0 && m.traces.n >= params_.bandwidth.min_samples &&
          e.squaredNorm() > params_.change_ratio * std::max(static_cast<double>(m.traces.E),
                                                            params_.bandwidth.error_floor);
      if (surprise && w > 0.5 && ++m.surprises >= params_.change_run) {
        // The light here changed: covariance resetting. A forgetting factor alone would keep
        // a fixed share of the old evidence (prod lambda_k converges), so the estimate would
        // stall short of the new value.
        rls.P = params_.rls.p_initial * Eigen::Matrix3d::Identity();
        rls.lambda = params_.rls.lambda_initial;
        m.traces = BandwidthTraces{};
        m.surprises = 0;
        ++m.resets;
      } else if (!surprise && w > 0.5) {
        m.surprises = 0;
      }
      if (!surprise) {
        UpdateBandwidth(&m, w, xbar.squaredNorm(), e.squaredNorm(), lambda_eff, params_.bandwidth);
      }
      m.b = static_cast<float>(std::min<double>(m.b, b_cap));
      if (batch.flags && (batch.flags[i] & geometry::kSampleSaturated)) ++m.saturated_samples;
    }
    m.rls = PackedRls::Pack(rls);
    keys_[touched[k]] = MakeKey(m);
    if (SupportRadius(m.b) > m.inserted_radius) grew[k] = 1;
  });
  for (size_t k = 0; k < touched.size(); ++k) {
    if (grew[k]) Insert(touched[k]);
  }
  stats.update_ms = MsSince(t0);
  ++version_;
  return stats;
}

std::shared_ptr<const IlluminationField> IlluminationLearner::Snapshot() {
  QueryParams q{params_.gate, params_.query_eps};
  return std::make_shared<const IlluminationField>(store_.Share(), store_.size(), grid_, q,
                                                   version_);
}

bool IlluminationLearner::Query(const Eigen::Vector3d& x, const Eigen::Vector3f& n,
                                Eigen::Vector3d* L) const {
  if (!grid_) return false;
  IlluminationField view(store_.Share(), store_.size(), grid_,
                         QueryParams{params_.gate, params_.query_eps}, version_);
  return view.QueryD(x, n, L) > 0;
}

bool IlluminationLearner::Saturated(size_t i) const {
  return store_[i].Intercept().maxCoeff() > params_.tau_max;
}

size_t IlluminationLearner::MemoryBytes() const {
  return store_.size() * sizeof(LocalModel) + (grid_ ? grid_->MemoryBytes() : 0) +
         slot_.capacity() * sizeof(int32_t) + keys_.capacity() * sizeof(ReachKey);
}

void IlluminationLearner::Restore(std::vector<LocalModel> models, double grid_cell_m) {
  store_ = ModelStore();
  grid_ = std::make_shared<ModelGrid>(grid_cell_m);
  slot_.clear();
  keys_.clear();
  key_origin_set_ = !models.empty();
  if (key_origin_set_) key_origin_ = models.front().x_c;
  for (auto& m : models) {
    const uint32_t id = store_.Add(m);
    keys_.push_back(MakeKey(store_[id]));
    Insert(id, /*fresh=*/true);
  }
  ++version_;
}

}  // namespace relume::illum
