#include "lib/illum/pixel_query.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include <tbb/blocked_range.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>

#include "lib/illum/weight_exp.h"

namespace relume::illum {

namespace {

typedef float F8 __attribute__((vector_size(32)));
typedef int32_t I8 __attribute__((vector_size(32)));
constexpr size_t kLanes = 8;

// One model, relative to the tile's origin, as the kernel reads it.
struct ModelLanes {
  float cx, cy, cz;
  float nx, ny, nz;
  float ux, uy, uz;
  float vx, vy, vz;
  float h;            // plane gate: |N_c . (x - x_c)| <= h
  float neg_inv_2b2;  // -1 / (2 b^2)
  float reach2;       // beyond this squared distance from x_c, no weight exceeds query_eps
  float beta[9];      // [intercept, slope_u, slope_v] of each channel
  float conf;         // ModelConfidence
  int32_t id;         // its id, for RunGroupsExcluding
};

// A tile's points in groups of eight lanes (fields of a structure of arrays), what Eq. 4 sums
// over its models at each, and each group's bounding box, eight groups a vector.
struct TileLanes {
  F8 *x, *y, *z, *nx, *ny, *nz;
  I8* valid;
  I8* exclude;  // the id of the model each point leaves out (-1: none)
  F8 *W, *Y0, *Y1, *Y2, *C;
  F8 *lo_x, *lo_y, *lo_z, *hi_x, *hi_y, *hi_z;
  size_t groups, box_vectors;
};

typedef int32_t I4 __attribute__((vector_size(16)));

template <class F>
[[gnu::always_inline]] inline F Max(F a, F b) {
  return a > b ? a : b;
}

// Bit l set where lane l of the comparison m holds: movemask, in generic vector operations (an
// intrinsic would tie the kernel to one target), about seven instructions where lane-by-lane
// extraction took thirty.
[[gnu::always_inline]] inline uint32_t LaneBits(I8 m) {
  const I8 w = m & I8{1, 2, 4, 8, 16, 32, 64, 128};
  I4 h = __builtin_shufflevector(w, w, 0, 1, 2, 3) | __builtin_shufflevector(w, w, 4, 5, 6, 7);
  h |= __builtin_shufflevector(h, h, 2, 3, 0, 1);
  h |= __builtin_shufflevector(h, h, 1, 0, 3, 2);
  return static_cast<uint32_t>(h[0]);
}

// Adds each model's weight, weighted prediction and weighted confidence at each of the tile's
// points: LocalModel::Weight's gates and Gaussian (with query_eps's cut), in float. A model
// reaches a few of a tile's groups: the others are passed over by their boxes.
template <class F, class I, bool kExclude>
[[gnu::always_inline]] inline void WeighModels(const ModelLanes* models, size_t count,
                                               const TileLanes& t, float cos_gate,
                                               float query_eps) {
  for (size_t k = 0; k < count; ++k) {
    const ModelLanes& m = models[k];
    for (size_t bv = 0; bv < t.box_vectors; ++bv) {
      const F ex = Max(Max(t.lo_x[bv] - m.cx, m.cx - t.hi_x[bv]), F{});
      const F ey = Max(Max(t.lo_y[bv] - m.cy, m.cy - t.hi_y[bv]), F{});
      const F ez = Max(Max(t.lo_z[bv] - m.cz, m.cz - t.hi_z[bv]), F{});
      const I near = ex * ex + ey * ey + ez * ez <= F{} + m.reach2;
      for (uint32_t bits = LaneBits(near); bits; bits &= bits - 1) {
        const size_t g = bv * kLanes + static_cast<size_t>(__builtin_ctz(bits));
        const F dx = t.x[g] - m.cx, dy = t.y[g] - m.cy, dz = t.z[g] - m.cz;
        const F nd = m.nx * t.nx[g] + m.ny * t.ny[g] + m.nz * t.nz[g];
        const F pd = m.nx * dx + m.ny * dy + m.nz * dz;
        const F u = m.ux * dx + m.uy * dy + m.uz * dz;
        const F v = m.vx * dx + m.vy * dy + m.vz * dz;
        F w = ExpNonPositiveFloat((u * u + v * v) * m.neg_inv_2b2);
        // GCC compares a vector with a scalar lane by lane: the scalars are splat first.
        const F h = F{} + m.h;
        I in = t.valid[g] & (nd >= F{} + cos_gate) & (pd <= h) & (pd >= -h) & (w > F{} + query_eps);
        if constexpr (kExclude) in &= t.exclude[g] != I{} + m.id;
        w = in ? w : F{};
        t.W[g] += w;
        t.Y0[g] += w * (m.beta[0] + m.beta[1] * u + m.beta[2] * v);
        t.Y1[g] += w * (m.beta[3] + m.beta[4] * u + m.beta[5] * v);
        t.Y2[g] += w * (m.beta[6] + m.beta[7] * u + m.beta[8] * v);
        t.C[g] += w * m.conf;
      }
    }
  }
}

using WeighFn = void (*)(const ModelLanes*, size_t, const TileLanes&, float, float);

template <bool kExclude>
void WeighGeneric(const ModelLanes* models, size_t count, const TileLanes& t, float cos_gate,
                  float query_eps) {
  WeighModels<F8, I8, kExclude>(models, count, t, cos_gate, query_eps);
}
#if defined(__x86_64__)
template <bool kExclude>
[[gnu::target("avx2,avx,fma")]] void WeighAvx2(const ModelLanes* models, size_t count,
                                               const TileLanes& t, float cos_gate,
                                               float query_eps) {
  WeighModels<F8, I8, kExclude>(models, count, t, cos_gate, query_eps);
}
#endif

WeighFn BestWeigh(bool exclude) {
#if defined(__x86_64__)
  static const bool avx2 = __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
  if (avx2) return exclude ? WeighAvx2<true> : WeighAvx2<false>;
#endif
  return exclude ? WeighGeneric<true> : WeighGeneric<false>;
}

// What every tile of one Run shares.
struct TileContext {
  const IlluminationField& field;
  const Eigen::Vector3f* x;
  const Eigen::Vector3f* n;
  Eigen::Vector3f* L;
  float* conf;
  const uint32_t* exclude;  // per point, the model it leaves out; may be null
  float* weight;            // per point, the sum of the weights that answer; may be null
  // Instead of L and conf: the images, at pixel[i] (PixelQuery::RunToImages); may be null.
  const PixelImages* images;
  const uint32_t* pixel;
  const ConfidenceParams& confidence;
  float cos_gate, query_eps;
  double reach2_per_b2;  // a support's squared radius over b^2, padded
  WeighFn weigh;
};

ModelLanes Lanes(const LocalModel& m, uint32_t id, const Eigen::Vector3d& origin,
                 const TileContext& c) {
  ModelLanes l;
  const Eigen::Vector3f x_c = (m.x_c - origin).cast<float>();
  l.cx = x_c.x(), l.cy = x_c.y(), l.cz = x_c.z();
  l.nx = m.N_c.x(), l.ny = m.N_c.y(), l.nz = m.N_c.z();
  l.ux = m.t_u.x(), l.uy = m.t_u.y(), l.uz = m.t_u.z();
  const Eigen::Vector3f t_v = m.t_v();
  l.vx = t_v.x(), l.vy = t_v.y(), l.vz = t_v.z();
  const double b = m.b;
  l.h = static_cast<float>(c.field.params().gate.plane_distance_bandwidths * b);
  l.neg_inv_2b2 = static_cast<float>(-1 / (2 * b * b));
  l.reach2 = static_cast<float>(c.reach2_per_b2 * b * b + 1e-12);
  for (int ch = 0; ch < 3; ++ch) {
    for (int r = 0; r < 3; ++r) l.beta[3 * ch + r] = m.rls.beta(r, ch);
  }
  l.conf = c.conf || c.images ? static_cast<float>(ModelConfidence(m, c.confidence)) : 0.0f;
  l.id = static_cast<int32_t>(id);
  return l;
}

struct TileScratch {
  // The tile's lanes, valid masks and group boxes, kept as floats and aligned by hand:
  // std::allocator does not see a vector typedef's alignment.
  std::vector<float> lanes;
  std::vector<ModelLanes> models;
  std::vector<uint32_t> ids;   // the tile's candidates, each once
  std::vector<uint64_t> seen;  // a bit per model, all clear between tiles
  std::vector<ModelGrid::Cell> cells;
  std::vector<const std::vector<uint32_t>*> lists;  // their candidates
  std::vector<uint32_t> tile_start, tile_points;    // a band's points, bucketed by tile
  size_t weighed = 0;
};

// The tile's points pts[0, np) into s's lanes (relative to *origin, the first finite one),
// with the groups' boxes, the tile's box [*lo, *hi] and the cells its points lie in (s.cells);
// returns the lanes, or none (groups 0) when no point is finite.
TileLanes LoadTile(TileScratch& s, const TileContext& c, const uint32_t* pts, size_t np,
                   Eigen::Vector3d* origin, Eigen::Vector3d* lo, Eigen::Vector3d* hi) {
  constexpr float kInf = std::numeric_limits<float>::infinity();
  const size_t groups = (np + kLanes - 1) / kLanes;
  const size_t box_vectors = (groups + kLanes - 1) / kLanes;
  s.lanes.resize((13 * groups + 6 * box_vectors + 1) * kLanes);
  F8* f = reinterpret_cast<F8*>((reinterpret_cast<uintptr_t>(s.lanes.data()) + sizeof(F8) - 1) &
                                ~(sizeof(F8) - 1));
  TileLanes t;
  F8** fields[] = {&t.x, &t.y, &t.z, &t.nx, &t.ny, &t.nz, &t.W, &t.Y0, &t.Y1, &t.Y2, &t.C};
  for (size_t k = 0; k < 11; ++k) *fields[k] = f + k * groups;
  t.valid = reinterpret_cast<I8*>(f + 11 * groups);
  t.exclude = reinterpret_cast<I8*>(f + 12 * groups);
  F8** boxes[] = {&t.lo_x, &t.lo_y, &t.lo_z, &t.hi_x, &t.hi_y, &t.hi_z};
  for (size_t k = 0; k < 6; ++k) *boxes[k] = f + 13 * groups + k * box_vectors;
  t.groups = groups;
  t.box_vectors = box_vectors;
  std::fill(f, f + 12 * groups, F8{});
  if (c.exclude) std::fill(t.exclude, t.exclude + groups, I8{} - 1);
  std::fill(f + 13 * groups, f + 13 * groups + 3 * box_vectors, F8{} + kInf);
  std::fill(f + 13 * groups + 3 * box_vectors, f + 13 * groups + 6 * box_vectors, F8{} - kInf);

  const ModelGrid* grid = c.field.grid();
  *lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  *hi = -*lo;
  bool any = false;
  s.cells.clear();
  for (size_t j = 0; j < np; ++j) {
    const uint32_t i = pts[j];
    if (!c.x[i].allFinite() || !c.n[i].allFinite()) continue;
    const Eigen::Vector3d xd = c.x[i].cast<double>();
    if (!any) *origin = xd, any = true;
    *lo = lo->cwiseMin(xd);
    *hi = hi->cwiseMax(xd);
    const Eigen::Vector3f rel = (xd - *origin).cast<float>();
    const size_t g = j / kLanes, l = j % kLanes, bv = g / kLanes, bl = g % kLanes;
    t.x[g][l] = rel.x(), t.y[g][l] = rel.y(), t.z[g][l] = rel.z();
    t.nx[g][l] = c.n[i].x(), t.ny[g][l] = c.n[i].y(), t.nz[g][l] = c.n[i].z();
    t.valid[g][l] = -1;
    if (c.exclude) t.exclude[g][l] = static_cast<int32_t>(c.exclude[i]);
    t.lo_x[bv][bl] = std::min(t.lo_x[bv][bl], rel.x());
    t.lo_y[bv][bl] = std::min(t.lo_y[bv][bl], rel.y());
    t.lo_z[bv][bl] = std::min(t.lo_z[bv][bl], rel.z());
    t.hi_x[bv][bl] = std::max(t.hi_x[bv][bl], rel.x());
    t.hi_y[bv][bl] = std::max(t.hi_y[bv][bl], rel.y());
    t.hi_z[bv][bl] = std::max(t.hi_z[bv][bl], rel.z());
    if (!grid) continue;
    const ModelGrid::Cell cell = grid->CellOf(xd);
    if (!s.cells.empty() && s.cells.back() == cell) continue;
    if (std::find(s.cells.begin(), s.cells.end(), cell) == s.cells.end()) s.cells.push_back(cell);
  }
  if (!any) t.groups = t.box_vectors = 0;
  return t;
}

// The models of s.cells' lists, each once, whose support may reach the box [lo, hi], into
// s.models relative to origin.
void GatherModels(TileScratch& s, const TileContext& c, const Eigen::Vector3d& origin,
                  const Eigen::Vector3d& lo, const Eigen::Vector3d& hi) {
  s.models.clear();
  const ModelGrid* grid = c.field.grid();
  if (!grid) return;
  const size_t models = c.field.models();
  size_t listed = 0;
  s.lists.clear();
  for (const ModelGrid::Cell& cell : s.cells) {
    const std::vector<uint32_t>* cand = grid->Candidates(cell);
    if (!cand) continue;
    s.lists.push_back(cand);
    listed += cand->size();
  }
  // Each once: a bit per model, set as it is met and cleared after the tile, without a branch
  // (whether a candidate was met before follows no pattern a predictor could learn).
  s.seen.resize((models + 63) / 64, 0);
  s.ids.resize(listed);
  size_t unique = 0;
  for (const std::vector<uint32_t>* cand : s.lists) {
    for (uint32_t id : *cand) {
      const bool fresh = id < models && !((s.seen[id >> 6] >> (id & 63)) & 1);
      s.seen[id >> 6] |= uint64_t{fresh} << (id & 63);
      s.ids[unique] = id;
      unique += fresh;
    }
  }
  s.ids.resize(unique);
  for (uint32_t id : s.ids) s.seen[id >> 6] = 0;
  // Records are scattered (stored as the models were created) and mostly out of cache: all of
  // the tile's misses are started before the first is waited on.
  for (uint32_t id : s.ids) __builtin_prefetch(&c.field.model(id));
  size_t kept = 0;
  for (uint32_t id : s.ids) {
    const LocalModel& m = c.field.model(id);
    const Eigen::Vector3d gap = (lo - m.x_c).cwiseMax(m.x_c - hi).cwiseMax(Eigen::Vector3d::Zero());
    const double b = m.b;
    s.ids[kept] = id;
    kept += gap.squaredNorm() <= c.reach2_per_b2 * b * b + 1e-12;
  }
  for (size_t k = 0; k < kept; ++k) {
    const char* r = reinterpret_cast<const char*>(&c.field.model(s.ids[k]));
    for (size_t line = 64; line < sizeof(LocalModel); line += 64) __builtin_prefetch(r + line);
  }
  for (size_t k = 0; k < kept; ++k) {
    s.models.push_back(Lanes(c.field.model(s.ids[k]), s.ids[k], origin, c));
  }
}

// Eq. 4 at lane l of group g, whose sum of weights is positive; the caller tests it is finite.
Eigen::Vector3f Estimate(const TileLanes& t, size_t g, size_t l) {
  const double W = t.W[g][l];
  return {static_cast<float>(t.Y0[g][l] / W), static_cast<float>(t.Y1[g][l] / W),
          static_cast<float>(t.Y2[g][l] / W)};
}

float Confidence(const TileContext& c, const TileLanes& t, size_t g, size_t l) {
  const double W = t.W[g][l];
  return static_cast<float>(t.C[g][l] / W * std::min(1.0, W / c.confidence.full_weight));
}

// The tile's answers into c.images, at each point's pixel: what QueryTile gives L and conf
// (NaN, or 0 confidence where no model answers), the estimate times the gain.
void WriteImages(const TileContext& c, const TileLanes& t, const uint32_t* pts, size_t np) {
  constexpr float kNan = std::numeric_limits<float>::quiet_NaN();
  const PixelImages& im = *c.images;
  const Eigen::Vector3f gain_bgr = im.gain_rgb.reverse();
  for (size_t j = 0; j < np; ++j) {
    const uint32_t i = pts[j];
    if (im.flags && (im.flags[i] & im.reject_mask)) continue;
    const size_t g = j / kLanes, l = j % kLanes;
    float* bgr = im.estimate_bgr + 3 * size_t{c.pixel[i]};
    float* conf = im.confidence + c.pixel[i];
    bgr[0] = bgr[1] = bgr[2] = kNan;
    if (t.groups == 0 || !t.valid[g][l]) {
      *conf = kNan;
      continue;
    }
    if (!(t.W[g][l] > 0)) {
      *conf = 0.0f;
      continue;
    }
    *conf = Confidence(c, t, g, l);
    const Eigen::Vector3f y = Estimate(t, g, l);
    if (!y.allFinite()) continue;
    bgr[0] = y.z() * gain_bgr[0];
    bgr[1] = y.y() * gain_bgr[1];
    bgr[2] = y.x() * gain_bgr[2];
  }
}

// Eq. 4 and the confidence at the tile's points pts[0, np).
void QueryTile(TileScratch& s, const TileContext& c, const uint32_t* pts, size_t np) {
  constexpr float kNan = std::numeric_limits<float>::quiet_NaN();
  Eigen::Vector3d origin = Eigen::Vector3d::Zero(), lo, hi;
  const TileLanes t = LoadTile(s, c, pts, np, &origin, &lo, &hi);
  if (t.groups > 0) {
    GatherModels(s, c, origin, lo, hi);
    c.weigh(s.models.data(), s.models.size(), t, c.cos_gate, c.query_eps);
    s.weighed += s.models.size();
  }
  if (c.images) {
    WriteImages(c, t, pts, np);
    return;
  }
  for (size_t j = 0; j < np; ++j) {
    const uint32_t i = pts[j];
    const size_t g = j / kLanes, l = j % kLanes;
    c.L[i].setConstant(kNan);
    if (t.groups == 0 || !t.valid[g][l]) {
      if (c.conf) c.conf[i] = kNan;
      if (c.weight) c.weight[i] = kNan;
      continue;
    }
    const double W = t.W[g][l];
    if (c.weight) c.weight[i] = static_cast<float>(W);
    if (!(W > 0)) {
      if (c.conf) c.conf[i] = 0.0f;
      continue;
    }
    if (c.conf) c.conf[i] = Confidence(c, t, g, l);
    const Eigen::Vector3f y = Estimate(t, g, l);
    if (y.allFinite()) c.L[i] = y;
  }
}

TileContext MakeContext(const IlluminationField& field, const Eigen::Vector3f* x,
                        const Eigen::Vector3f* n, Eigen::Vector3f* L, float* conf,
                        const uint32_t* exclude, float* weight, const PixelImages* images,
                        const uint32_t* pixel, const ConfidenceParams& confidence) {
  const QueryParams& qp = field.params();
  const float cos_gate = static_cast<float>(std::cos(qp.gate.max_normal_angle_deg * M_PI / 180.0));
  const float query_eps = static_cast<float>(qp.query_eps);
  // Where a model's gated weight can exceed query_eps: |xbar|^2 < 2 ln(1/eps) b^2 in its tangent
  // plane, |N_c . (x - x_c)| <= gate b across it; padded for the float test's rounding.
  const double reach2_per_b2 =
      (2 * std::log(1 / qp.query_eps) +
       qp.gate.plane_distance_bandwidths * qp.gate.plane_distance_bandwidths) *
      (1 + 1e-4);
  return {
      field,  x,     n,          L,        conf,      exclude,       weight,
      images, pixel, confidence, cos_gate, query_eps, reach2_per_b2, BestWeigh(exclude != nullptr)};
}

}  // namespace

struct PixelQuery::Scratch {
  tbb::enumerable_thread_specific<TileScratch> threads;
};

PixelQuery::PixelQuery(PixelQueryParams params)
    : params_(params), scratch_(std::make_unique<Scratch>()) {
  if (params_.tile_points < 1) throw std::invalid_argument("PixelQuery: tile_points must be >= 1");
}

PixelQuery::~PixelQuery() = default;

void PixelQuery::Run(const IlluminationField& field, const Eigen::Vector3f* x,
                     const Eigen::Vector3f* n, const uint32_t* pixel_index, size_t count,
                     int image_width, int image_height, Eigen::Vector3f* L, float* conf) {
  Tiles(field, x, n, pixel_index, count, image_width, image_height, L, conf, nullptr);
}

void PixelQuery::RunToImages(const IlluminationField& field, const Eigen::Vector3f* x,
                             const Eigen::Vector3f* n, const uint32_t* pixel_index, size_t count,
                             int image_width, int image_height, const PixelImages& out) {
  if (!out.estimate_bgr || !out.confidence) {
    throw std::invalid_argument("PixelQuery: RunToImages needs both images");
  }
  if (!(out.gain_rgb.allFinite() && out.gain_rgb.minCoeff() > 0)) {
    throw std::invalid_argument("PixelQuery: the images' gain is not finite and positive");
  }
  Tiles(field, x, n, pixel_index, count, image_width, image_height, nullptr, nullptr, &out);
}

void PixelQuery::Tiles(const IlluminationField& field, const Eigen::Vector3f* x,
                       const Eigen::Vector3f* n, const uint32_t* pixel_index, size_t count,
                       int image_width, int image_height, Eigen::Vector3f* L, float* conf,
                       const PixelImages* images) {
  tiles_ = models_weighed_ = 0;
  if (count == 0) return;
  if (image_width <= 0 || image_height <= 0) {
    throw std::invalid_argument("PixelQuery: image size " + std::to_string(image_width) + "x" +
                                std::to_string(image_height));
  }
  const uint32_t width = static_cast<uint32_t>(image_width);
  const uint64_t pixels = uint64_t{width} * static_cast<uint64_t>(image_height);
  bool sorted = true;
  for (size_t i = 0; i < count; ++i) {
    if (pixel_index[i] >= pixels) {
      throw std::invalid_argument("PixelQuery: point " + std::to_string(i) + " has pixel index " +
                                  std::to_string(pixel_index[i]) + ", outside the " +
                                  std::to_string(image_width) + "x" + std::to_string(image_height) +
                                  " image");
    }
    sorted &= i == 0 || pixel_index[i - 1] <= pixel_index[i];
  }
  // The points in pixel order: as given (a ray-caster's), or sorted.
  order_.clear();
  if (!sorted) {
    order_.resize(count);
    for (size_t i = 0; i < count; ++i) order_[i] = static_cast<uint32_t>(i);
    std::stable_sort(order_.begin(), order_.end(),
                     [&](uint32_t a, uint32_t b) { return pixel_index[a] < pixel_index[b]; });
  }
  const uint32_t* seq = sorted ? nullptr : order_.data();
  auto point = [&](size_t k) { return seq ? seq[k] : static_cast<uint32_t>(k); };
  // The first position (in pixel order) at or after pixel p.
  auto first_at = [&](uint64_t p) {
    size_t lo = 0, hi = count;
    while (lo < hi) {
      const size_t mid = (lo + hi) / 2;
      if (pixel_index[point(mid)] < p)
        lo = mid + 1;
      else
        hi = mid;
    }
    return lo;
  };

  // Square tiles of tile_points x tile_points points at the points' mean spacing in the image,
  // in bands of one tile's height.
  const double spacing = std::sqrt(static_cast<double>(pixels) / static_cast<double>(count));
  const uint32_t tile_px = static_cast<uint32_t>(params_.tile_points) *
                           static_cast<uint32_t>(std::max(1L, std::lround(spacing)));
  const uint32_t tiles_x = (width + tile_px - 1) / tile_px;
  const uint32_t bands = (static_cast<uint32_t>(image_height) + tile_px - 1) / tile_px;

  const TileContext context = MakeContext(field, x, n, L, images ? nullptr : conf, nullptr, nullptr,
                                          images, pixel_index, params_.confidence);

  tbb::parallel_for(tbb::blocked_range<uint32_t>(0, bands, 1), [&](const auto& r) {
    TileScratch& s = scratch_->threads.local();
    for (uint32_t band = r.begin(); band != r.end(); ++band) {
      const uint32_t y0 = band * tile_px;
      const uint32_t y1 = std::min<uint32_t>(y0 + tile_px, static_cast<uint32_t>(image_height));
      // The band's points by tile: row by row, each row's points in pixel order, so a tile's
      // boundary is passed, never computed by a division.
      s.tile_start.assign(tiles_x + 1, 0);
      const size_t band_begin = first_at(uint64_t{y0} * width);
      const size_t band_end = first_at(uint64_t{y1} * width);
      for (int pass = 0; pass < 2; ++pass) {
        size_t k = band_begin;
        for (uint32_t y = y0; y < y1; ++y) {
          const uint64_t row = uint64_t{y} * width;
          uint32_t tile = 0;
          uint64_t next = row + tile_px;
          for (; k < band_end && pixel_index[point(k)] < row + width; ++k) {
            while (pixel_index[point(k)] >= next) ++tile, next += tile_px;
            if (pass == 0) {
              ++s.tile_start[tile + 1];
            } else {
              s.tile_points[s.tile_start[tile]++] = point(k);
            }
          }
        }
        if (pass == 0) {
          for (uint32_t t = 0; t < tiles_x; ++t) s.tile_start[t + 1] += s.tile_start[t];
          s.tile_points.resize(band_end - band_begin);
        } else {
          for (uint32_t t = tiles_x; t > 0; --t) s.tile_start[t] = s.tile_start[t - 1];
          s.tile_start[0] = 0;
        }
      }
      for (uint32_t t = 0; t < tiles_x; ++t) {
        const uint32_t* pts = s.tile_points.data() + s.tile_start[t];
        const size_t np = s.tile_start[t + 1] - s.tile_start[t];
        if (np > 0) QueryTile(s, context, pts, np);
      }
    }
  });
  tiles_ = size_t{tiles_x} * bands;
  for (auto& s : scratch_->threads) {
    models_weighed_ += s.weighed;
    s.weighed = 0;
  }
}

void PixelQuery::RunGroups(const IlluminationField& field, const Eigen::Vector3f* x,
                           const Eigen::Vector3f* n, size_t points, const uint32_t* order,
                           size_t count, Eigen::Vector3f* L, float* conf) {
  Groups(field, x, n, nullptr, points, order, count, L, conf, nullptr);
}

void PixelQuery::RunGroupsExcluding(const IlluminationField& field, const Eigen::Vector3f* x,
                                    const Eigen::Vector3f* n, const uint32_t* exclude,
                                    size_t points, const uint32_t* order, size_t count,
                                    Eigen::Vector3f* L, float* weight) {
  Groups(field, x, n, exclude, points, order, count, L, nullptr, weight);
}

void PixelQuery::Groups(const IlluminationField& field, const Eigen::Vector3f* x,
                        const Eigen::Vector3f* n, const uint32_t* exclude, size_t points,
                        const uint32_t* order, size_t count, Eigen::Vector3f* L, float* conf,
                        float* weight) {
  tiles_ = models_weighed_ = 0;
  for (size_t k = 0; k < count; ++k) {
    if (order[k] >= points) {
      throw std::invalid_argument("PixelQuery: order entry " + std::to_string(k) + " is " +
                                  std::to_string(order[k]) + ", past the " +
                                  std::to_string(points) + " points");
    }
  }
  const size_t group = static_cast<size_t>(params_.tile_points) * params_.tile_points;
  const size_t groups = (count + group - 1) / group;
  const TileContext context =
      MakeContext(field, x, n, L, conf, exclude, weight, nullptr, nullptr, params_.confidence);
  tbb::parallel_for(tbb::blocked_range<size_t>(0, groups, 16), [&](const auto& r) {
    TileScratch& s = scratch_->threads.local();
    for (size_t g = r.begin(); g != r.end(); ++g) {
      const size_t begin = g * group;
      QueryTile(s, context, order + begin, std::min(group, count - begin));
    }
  });
  tiles_ = groups;
  for (auto& s : scratch_->threads) {
    models_weighed_ += s.weighed;
    s.weighed = 0;
  }
}

}  // namespace relume::illum
