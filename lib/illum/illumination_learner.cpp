#include "lib/illum/illumination_learner.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include <tbb/parallel_for.h>

#include "lib/geometry/sample_flags.h"

namespace relume::illum {

namespace {
constexpr size_t kBlock = 2048;  // fixed sample blocks: the partition never depends on threads

struct Pair {
  uint32_t model;
  uint32_t sample;
};
}  // namespace

IlluminationLearner::IlluminationLearner(const LearnerParams& p)
    : params_(p), cos_gate_(std::cos(p.gate.max_normal_angle_deg * M_PI / 180.0)) {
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
  // Where the weight falls to query_eps, widened by the plane-distance gate.
  const double r = b * std::sqrt(2 * std::log(1 / params_.query_eps));
  const double d = params_.gate.plane_distance_bandwidths * b;
  return std::sqrt(r * r + d * d);
}

ModelGrid& IlluminationLearner::MutableGrid() {
  if (grid_.use_count() > 1) grid_ = std::make_shared<ModelGrid>(*grid_);  // a snapshot holds it
  return *grid_;
}

void IlluminationLearner::Insert(uint32_t id) {
  LocalModel& m = store_.Write(id);
  // A margin, so that a growing bandwidth does not re-insert the model at every step.
  m.inserted_radius = static_cast<float>(1.25 * SupportRadius(m.b));
  // The support is a disc: the Gaussian's reach in the tangent plane, the plane gate across it.
  const double b = m.inserted_radius / SupportRadius(1.0);
  MutableGrid().InsertDisc(id, m.x_c, m.N_c.cast<double>().normalized(),
                           b * std::sqrt(2 * std::log(1 / params_.query_eps)),
                           b * params_.gate.plane_distance_bandwidths);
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
    cell = 2 * SupportRadius(med);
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
  const double eps = params_.eps;

  // 1. Neighbours among the models that exist at the start of the frame.
  const size_t blocks = (batch.count + kBlock - 1) / kBlock;
  std::vector<std::vector<Pair>> block_pairs(blocks);
  std::vector<std::vector<uint32_t>> block_orphans(blocks);
  std::vector<size_t> block_flagged(blocks, 0), block_nonfinite(blocks, 0);
  const ModelGrid& grid = *grid_;
  tbb::parallel_for(size_t{0}, blocks, [&](size_t blk) {
    const size_t begin = blk * kBlock, end = std::min(batch.count, begin + kBlock);
    auto& pairs = block_pairs[blk];
    pairs.reserve(4 * (end - begin));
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
      bool found = false;
      if (const auto* cand = grid.Candidates(x)) {
        for (uint32_t id : *cand) {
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

  // 2. Creation, in pixel order, against the models created so far in this frame.
  const size_t first_new = store_.size();
  std::vector<Pair> new_pairs;
  for (size_t b = 0; b < blocks; ++b) {
    for (uint32_t i : block_orphans[b]) {
      const Eigen::Vector3d x = batch.position_world[i].cast<double>();
      const Eigen::Vector3f& nf = batch.normal_world[i];
      bool found = false;
      if (const auto* cand = grid_->Candidates(x)) {
        for (uint32_t id : *cand) {
          if (id >= first_new && store_[id].Weight(x, nf, params_.gate, cos_gate_) > eps) {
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
      Insert(id);
      new_pairs.push_back({id, i});
      ++stats.created;
    }
  }

  // 3. Bucket the pairs by model, each model's samples in pixel order (a counting sort).
  slot_.resize(store_.size(), -1);
  std::vector<uint32_t> touched;
  std::vector<uint32_t> counts;
  auto count_pair = [&](const Pair& p) {
    if (slot_[p.model] < 0) {
      slot_[p.model] = static_cast<int32_t>(touched.size());
      touched.push_back(p.model);
      counts.push_back(0);
    }
    ++counts[slot_[p.model]];
  };
  for (const auto& v : block_pairs) {
    for (const Pair& p : v) count_pair(p);
  }
  for (const Pair& p : new_pairs) count_pair(p);
  std::vector<uint32_t> offset(touched.size() + 1, 0);
  for (size_t k = 0; k < touched.size(); ++k) offset[k + 1] = offset[k] + counts[k];
  std::vector<uint32_t> samples(offset.back());
  std::vector<uint32_t> fill(offset.begin(), offset.end() - 1);
  for (const auto& v : block_pairs) {
    for (const Pair& p : v) samples[fill[slot_[p.model]]++] = p.sample;
  }
  for (const Pair& p : new_pairs) samples[fill[slot_[p.model]]++] = p.sample;
  stats.pairs = samples.size();
  stats.updated_models = touched.size();

  // 4. Updates: models are independent; each replays its samples in a fixed pseudo-random order.
  // Pixel order is a raster sweep across the model, so its a-priori errors would grow with the
  // sweep rather than with distance from the centre, and bias the bandwidth gradient; a hash of
  // the sample index decorrelates them and stays independent of the thread count.
  for (uint32_t id : touched) store_.Own(id);
  if (params_.shuffle_samples) {
    // Keys hashed once per sample, not once per comparison.
    std::vector<uint64_t> key(batch.count);
    tbb::parallel_for(size_t{0}, batch.count, [&](size_t i) {
      uint64_t z = i + 0x9E3779B97F4A7C15ULL;
      z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
      z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
      key[i] = z ^ (z >> 31);
    });
    tbb::parallel_for(size_t{0}, touched.size(), [&](size_t k) {
      std::sort(samples.begin() + offset[k], samples.begin() + offset[k + 1],
                [&](uint32_t a, uint32_t b) { return key[a] < key[b]; });
    });
  }
  std::vector<uint8_t> grew(touched.size(), 0);
  // The grid was sized for the bandwidths of the first frame; a model may reach at most
  // kMaxCellReach cells beyond its own, which bounds both insertion work and query fan-in
  // (a millimetre-scale room must not let b grow to the absolute b_max).
  constexpr double kMaxCellReach = 4.0;
  const double b_cap = std::min(params_.bandwidth.b_max,
                                kMaxCellReach * grid_->cell_m() / (1.25 * SupportRadius(1.0)));
  tbb::parallel_for(size_t{0}, touched.size(), [&](size_t k) {
    LocalModel& m = store_.Write(touched[k]);
    RlsState rls = m.rls.Unpack();
    for (uint32_t j = offset[k]; j < offset[k + 1]; ++j) {
      const uint32_t i = samples[j];
      const Eigen::Vector3d x = batch.position_world[i].cast<double>();
      const double w = m.Weight(x, batch.normal_world[i], params_.gate, cos_gate_);
      if (w < params_.rls.min_weight) continue;
      const Eigen::Vector2d xbar = m.Tangent(x);
      const Eigen::Vector3d y = batch.radiance[i].cast<double>();
      const double lambda_before = rls.lambda;
      Eigen::Vector3d e;
      if (!RlsUpdate(&rls, Eigen::Vector3d(1.0, xbar.x(), xbar.y()), y, w, params_.rls, &e))
        continue;
      const double lambda_eff =
          params_.rls.weighted_forgetting ? std::pow(lambda_before, w) : lambda_before;
      if (params_.change_ratio > 0 && w > 0.5 && m.traces.n >= params_.bandwidth.min_samples) {
        const bool surprise =
            e.squaredNorm() >
            params_.change_ratio *
                std::max(static_cast<double>(m.traces.E), params_.bandwidth.error_floor);
        m.surprises = surprise ? m.surprises + 1 : 0;
        if (m.surprises >= params_.change_run) {
          // The light here changed: covariance resetting. A forgetting factor alone would keep
          // a fixed share of the old evidence (prod lambda_k converges), so the estimate would
          // stall short of the new value.
          rls.P = params_.rls.p_initial * Eigen::Matrix3d::Identity();
          rls.lambda = params_.rls.lambda_initial;
          m.traces = BandwidthTraces{};
          m.surprises = 0;
          ++m.resets;
        }
      }
      UpdateBandwidth(&m, w, xbar.squaredNorm(), e.squaredNorm(), lambda_eff, params_.bandwidth);
      m.b = static_cast<float>(std::min<double>(m.b, b_cap));
      if (batch.flags && (batch.flags[i] & geometry::kSampleSaturated)) ++m.saturated_samples;
    }
    m.rls = PackedRls::Pack(rls);
    if (SupportRadius(m.b) > m.inserted_radius) grew[k] = 1;
  });
  for (size_t k = 0; k < touched.size(); ++k) {
    slot_[touched[k]] = -1;
    if (grew[k]) Insert(touched[k]);
  }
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
         slot_.capacity() * sizeof(int32_t);
}

void IlluminationLearner::Restore(std::vector<LocalModel> models, double grid_cell_m) {
  store_ = ModelStore();
  grid_ = std::make_shared<ModelGrid>(grid_cell_m);
  slot_.clear();
  for (auto& m : models) {
    const uint32_t id = store_.Add(m);
    Insert(id);
  }
  ++version_;
}

}  // namespace relume::illum
