#include "lib/illum/emitter_fit.h"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <limits>
#include <map>
#include <numeric>
#include <random>
#include <string>
#include <tuple>

#include <ceres/ceres.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_sort.h>

#include "lib/core/param_error.h"
#include "lib/illum/pixel_query.h"

namespace relume::illum {
namespace {

using Clock = std::chrono::steady_clock;

double MsSince(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

}  // namespace

void Validate(const EmitterFitParams& p) {
  auto need = [](bool ok, const char* name, const char* what) {
    if (!ok) throw core::ParamError(name, what);
  };
  need(p.tau_max > 0, "tau_max", "must be > 0");
  need(p.min_saturated_share > 0 && p.min_saturated_share <= 1, "min_saturated_share",
       "must be in (0, 1]");
  need(p.points >= 8, "points", "must be >= 8");
  need(p.irradiance_rays >= 4, "irradiance_rays", "must be >= 4");
  // The fit holds every ray's hit at once (about 45 bytes a ray) to ask the field in cell order,
  // indexed in 24 bits: the rays cast are the square nearest irradiance_rays, at most 1.56 times
  // it from 4 on.
  need(static_cast<double>(p.points) * p.irradiance_rays <= double{1 << 23}, "irradiance_rays",
       "times points must be at most 8388608 (the fit holds each ray's hit)");
  need(p.emitter_samples >= 1, "emitter_samples", "must be >= 1");
  need(p.rho_prior > 0 && p.rho_prior <= 1, "rho_prior", "must be in (0, 1]");
  need(p.rho_prior_weight >= 0, "rho_prior_weight", "must be >= 0");
  need(p.min_unseen_share >= 0 && p.min_unseen_share <= 1, "min_unseen_share", "must be in [0, 1]");
  need(p.max_unseen_scale > 0 && std::isfinite(p.max_unseen_scale), "max_unseen_scale",
       "must be > 0 and finite");
  need(p.cauchy_scale > 0, "cauchy_scale", "must be > 0");
  need(p.region_normal_deg >= 0 && p.region_normal_deg < 90, "region_normal_deg",
       "must be in [0, 90)");
  need(p.region_plane_m >= 0, "region_plane_m", "must be >= 0");
  need(p.unexplained_rho > 0, "unexplained_rho", "must be > 0");
  need(p.unexplained_share >= 0 && p.unexplained_share <= 1, "unexplained_share",
       "must be in [0, 1]");
  need(p.saturation_level > 0, "saturation_level", "must be > 0");
}

namespace {

Eigen::Vector3f TriangleNormal(const core::TriangleMesh& m, uint32_t t, float* area) {
  const Eigen::Vector3i& f = m.triangles[t];
  const Eigen::Vector3f c =
      (m.vertices[f[1]] - m.vertices[f[0]]).cross(m.vertices[f[2]] - m.vertices[f[0]]);
  *area = 0.5f * c.norm();
  return c.normalized();
}

// The room-mesh triangle under each model: a short ray down its normal.
std::vector<int32_t> TrianglesUnder(const geometry::EmbreeScene& scene, const IlluminationField& f,
                                    const std::vector<uint32_t>& ids) {
  std::vector<geometry::Ray> rays(ids.size());
  for (size_t k = 0; k < ids.size(); ++k) {
    const LocalModel& m = f.model(ids[k]);
    const Eigen::Vector3f x = m.x_c.cast<float>();
    rays[k] = {x + 2e-3f * m.N_c, -m.N_c, 0.0f, 6e-3f};
  }
  std::vector<geometry::Hit> hits(ids.size());
  scene.Intersect(rays.data(), hits.data(), rays.size());
  std::vector<int32_t> tri(ids.size(), -1);
  for (size_t k = 0; k < ids.size(); ++k) {
    if (hits[k].valid()) tri[k] = static_cast<int32_t>(hits[k].prim_id);
  }
  return tri;
}

struct UnionFind {
  std::vector<uint32_t> parent;
  explicit UnionFind(size_t n) : parent(n) { std::iota(parent.begin(), parent.end(), 0u); }
  uint32_t Find(uint32_t a) {
    while (parent[a] != a) a = parent[a] = parent[parent[a]];
    return a;
  }
  void Join(uint32_t a, uint32_t b) { parent[Find(a)] = Find(b); }
};

// Emitters from the saturated models: triangles where they are the majority, joined where
// triangles share a vertex (welded at 0.1 mm). *measured gets the models whose intercepts are
// all below tau_max, in order, as before LocalModel's clipped-share rule: at a fixed exposure the
// fit then measures the same points (room_a and room_c have 0 and 1 models saturated by that rule
// alone). The fit is sensitive to its points: with those models left out, the sim scene
// spot_and_panel's panel read 47 % high in blue, where it reads 19 % high.
void Detect(const core::TriangleMesh& room, const geometry::EmbreeScene& scene,
            const IlluminationField& field, const EmitterFitParams& p, core::EmitterSet* out,
            std::vector<uint32_t>* measured) {
  const size_t n = field.models();
  std::vector<uint32_t> saturated, unsaturated;
  for (size_t i = 0; i < n; ++i) {
    const LocalModel& m = field.model(i);
    const Eigen::Vector3d c = m.Intercept();
    if (!c.allFinite()) continue;
    (m.Saturated(p.tau_max) ? saturated : unsaturated).push_back(static_cast<uint32_t>(i));
    if (!(c.maxCoeff() > p.tau_max)) measured->push_back(static_cast<uint32_t>(i));
  }
  out->triangle_emitter.assign(room.triangles.size(), -1);
  if (saturated.empty()) return;
  // Unsaturated models are many and alike: a stride of them, each counted for the stride.
  const size_t stride = std::max<size_t>(1, unsaturated.size() / (8 * saturated.size() + 1));
  std::vector<uint32_t> sampled;
  for (size_t k = 0; k < unsaturated.size(); k += stride) sampled.push_back(unsaturated[k]);
  const std::vector<int32_t> sat_tri = TrianglesUnder(scene, field, saturated);
  const std::vector<int32_t> uns_tri = TrianglesUnder(scene, field, sampled);
  std::vector<double> sat_count(room.triangles.size(), 0), all_count(room.triangles.size(), 0);
  for (int32_t t : sat_tri) {
    if (t >= 0) ++sat_count[t], ++all_count[t];
  }
  for (int32_t t : uns_tri) {
    if (t >= 0) all_count[t] += static_cast<double>(stride);
  }
  std::vector<uint32_t> emitting;
  for (size_t t = 0; t < room.triangles.size(); ++t) {
    if (sat_count[t] >= static_cast<double>(p.min_saturated_models) &&
        sat_count[t] >= p.min_saturated_share * all_count[t]) {
      emitting.push_back(static_cast<uint32_t>(t));
    }
  }
  if (emitting.empty()) return;
  // Join through shared (welded) vertices.
  UnionFind uf(emitting.size());
  std::map<std::tuple<int64_t, int64_t, int64_t>, uint32_t> first_at;
  for (uint32_t e = 0; e < emitting.size(); ++e) {
    for (int c = 0; c < 3; ++c) {
      const Eigen::Vector3f& v = room.vertices[room.triangles[emitting[e]][c]];
      const auto key = std::make_tuple(std::llround(v.x() * 1e4), std::llround(v.y() * 1e4),
                                       std::llround(v.z() * 1e4));
      auto [it, fresh] = first_at.emplace(key, e);
      if (!fresh) uf.Join(e, it->second);
    }
  }
  std::map<uint32_t, size_t> component;
  for (uint32_t e = 0; e < emitting.size(); ++e) {
    const uint32_t root = uf.Find(e);
    if (!component.count(root)) {
      component[root] = out->emitters.size();
      out->emitters.emplace_back();
    }
    const size_t k = component[root];
    out->emitters[k].triangles.push_back(emitting[e]);
    out->triangle_emitter[emitting[e]] = static_cast<int32_t>(k);
  }
  // Which side each emitter faces, and what saturation says about it: from its models.
  std::vector<Eigen::Vector3d> facing(out->emitters.size(), Eigen::Vector3d::Zero());
  std::vector<std::vector<const LocalModel*>> models(out->emitters.size());
  for (size_t s = 0; s < saturated.size(); ++s) {
    if (sat_tri[s] < 0 || out->triangle_emitter[sat_tri[s]] < 0) continue;
    const size_t k = static_cast<size_t>(out->triangle_emitter[sat_tri[s]]);
    const LocalModel& m = field.model(saturated[s]);
    facing[k] += m.N_c.cast<double>();
    models[k].push_back(&m);
    ++out->emitters[k].saturated_models;
  }
  for (size_t k = 0; k < out->emitters.size(); ++k) {
    core::Emitter& em = out->emitters[k];
    Eigen::Vector3d n = Eigen::Vector3d::Zero(), c = Eigen::Vector3d::Zero();
    for (uint32_t t : em.triangles) {
      float a = 0;
      Eigen::Vector3f tn = TriangleNormal(room, t, &a);
      if (tn.cast<double>().dot(facing[k]) < 0) tn = -tn;
      const Eigen::Vector3i& f = room.triangles[t];
      const Eigen::Vector3f centre =
          (room.vertices[f[0]] + room.vertices[f[1]] + room.vertices[f[2]]) / 3;
      em.area_m2 += a;
      n += a * tn.cast<double>();
      c += a * centre.cast<double>();
    }
    em.normal_world = n.normalized().cast<float>();
    em.centroid_world = (c / std::max(1e-12, em.area_m2)).cast<float>();
    // Per channel: saturated in most of its models, the channel is at least their median
    // intercept, and at least the saturation level where most of them exceed tau_max (a gain
    // above 1 divides a clipped sample below it: the sample then bounds the light only by
    // itself); otherwise it was measured, and its median is the answer.
    for (int ch = 0; ch < 3; ++ch) {
      std::vector<double> v;
      size_t over = 0, saturated_here = 0;
      for (const LocalModel* m : models[k]) {
        const double c = m->Intercept()[ch];
        v.push_back(c);
        over += c > p.tau_max;
        saturated_here += (m->SaturatedChannels(p.tau_max) >> ch) & 1;
      }
      std::sort(v.begin(), v.end());
      const double median = v.empty() ? 0 : v[v.size() / 2];
      double lower = median;
      if (2 * saturated_here >= v.size()) {
        em.saturated_channels |= static_cast<uint8_t>(1 << ch);
        if (2 * over >= v.size()) lower = std::max(p.saturation_level, median);
      }
      em.radiance_lower_rgb[ch] = static_cast<float>(lower);
    }
  }
}

struct Point {
  Eigen::Vector3f x = Eigen::Vector3f::Zero(), n = Eigen::Vector3f::Zero();
  Eigen::Vector3f L = Eigen::Vector3f::Zero();  // its radiance (the model's intercept)
  Eigen::Vector3f E = Eigen::Vector3f::Zero();  // irradiance from the rest of the room
  // The part of E from directions with no estimate, at the mean radiance of the others: the fit
  // scales it (ChannelFit::unseen_scale), and E then holds the scaled sum.
  Eigen::Vector3f E_unseen = Eigen::Vector3f::Zero();
  std::vector<float> F;  // per emitter
  int32_t triangle = -1;
  int32_t rho_key = -1;  // the planar region whose reflectance it shares
};

}  // namespace

std::vector<int32_t> PlanarRegions(const core::TriangleMesh& m, double normal_deg, double plane_m) {
  const size_t T = m.triangles.size();
  std::vector<Eigen::Vector3f> normal(T), centre(T);
  std::vector<float> area(T);
  for (size_t t = 0; t < T; ++t) {
    normal[t] = TriangleNormal(m, static_cast<uint32_t>(t), &area[t]);
    const Eigen::Vector3i& f = m.triangles[t];
    centre[t] = (m.vertices[f[0]] + m.vertices[f[1]] + m.vertices[f[2]]) / 3;
  }
  // Triangles by welded vertex.
  std::map<std::tuple<int64_t, int64_t, int64_t>, std::vector<uint32_t>> at;
  std::vector<std::array<std::vector<uint32_t>*, 3>> corners(T);
  for (size_t t = 0; t < T; ++t) {
    for (int c = 0; c < 3; ++c) {
      const Eigen::Vector3f& v = m.vertices[m.triangles[t][c]];
      auto& list = at[std::make_tuple(std::llround(v.x() * 1e4), std::llround(v.y() * 1e4),
                                      std::llround(v.z() * 1e4))];
      list.push_back(static_cast<uint32_t>(t));
      corners[t][c] = &list;
    }
  }
  std::vector<uint32_t> order(T);
  std::iota(order.begin(), order.end(), 0u);
  std::stable_sort(order.begin(), order.end(),
                   [&](uint32_t a, uint32_t b) { return area[a] > area[b]; });
  const float cos_max = static_cast<float>(std::cos(normal_deg * M_PI / 180));
  std::vector<int32_t> region(T, -1);
  int32_t next = 0;
  std::vector<uint32_t> stack;
  for (uint32_t seed : order) {
    if (region[seed] >= 0) continue;
    const int32_t r = next++;
    region[seed] = r;
    stack.assign(1, seed);
    while (!stack.empty()) {
      const uint32_t t = stack.back();
      stack.pop_back();
      for (int c = 0; c < 3; ++c) {
        for (uint32_t u : *corners[t][c]) {
          if (region[u] >= 0 || !(normal[u].dot(normal[seed]) >= cos_max) ||
              !(std::abs(normal[seed].dot(centre[u] - centre[seed])) <= plane_m)) {
            continue;
          }
          region[u] = r;
          stack.push_back(u);
        }
      }
    }
  }
  return region;
}

namespace {

// Points evenly spread over the unsaturated models, off the emitters, with their irradiance.
std::vector<Point> Measure(const core::TriangleMesh& room, const geometry::EmbreeScene& scene,
                           const IlluminationField& field, const EmitterFitParams& p,
                           const core::EmitterSet& set, const std::vector<uint32_t>& unsaturated,
                           const std::vector<int32_t>* regions) {
  std::vector<Point> points;
  if (unsaturated.empty()) return points;
  const size_t want = static_cast<size_t>(p.points);
  const double step = std::max(1.0, static_cast<double>(unsaturated.size()) / want);
  std::vector<uint32_t> ids;
  for (double k = 0; k < static_cast<double>(unsaturated.size()) && ids.size() < want; k += step) {
    ids.push_back(unsaturated[static_cast<size_t>(k)]);
  }
  const std::vector<int32_t> tri = TrianglesUnder(scene, field, ids);
  for (size_t k = 0; k < ids.size(); ++k) {
    if (tri[k] < 0 || set.triangle_emitter[tri[k]] >= 0) continue;
    const LocalModel& m = field.model(ids[k]);
    Point pt;
    pt.x = m.x_c.cast<float>();
    pt.n = m.N_c;
    pt.L = m.Intercept().cast<float>().cwiseMax(0.0f);
    pt.triangle = tri[k];
    points.push_back(std::move(pt));
  }
  for (Point& pt : points) pt.rho_key = (*regions)[pt.triangle];
  // Area samples on each emitter, shared by every point: stratified over the triangles' areas.
  struct AreaSample {
    Eigen::Vector3f y, n;
    float weight;  // area / samples
  };
  std::vector<std::vector<AreaSample>> samples(set.emitters.size());
  std::mt19937_64 gen(p.seed);
  std::uniform_real_distribution<float> U(0, 1);
  for (size_t k = 0; k < set.emitters.size(); ++k) {
    const core::Emitter& em = set.emitters[k];
    std::vector<float> cdf;
    float total = 0;
    for (uint32_t t : em.triangles) {
      float a = 0;
      TriangleNormal(room, t, &a);
      cdf.push_back(total += a);
    }
    const int S = p.emitter_samples;
    for (int s = 0; s < S; ++s) {
      const float u = (s + U(gen)) / S * total;
      const size_t j =
          static_cast<size_t>(std::lower_bound(cdf.begin(), cdf.end(), u) - cdf.begin());
      const Eigen::Vector3i& f = room.triangles[em.triangles[std::min(j, cdf.size() - 1)]];
      float a = U(gen), b = U(gen);
      if (a + b > 1) a = 1 - a, b = 1 - b;
      const Eigen::Vector3f y = room.vertices[f[0]] +
                                a * (room.vertices[f[1]] - room.vertices[f[0]]) +
                                b * (room.vertices[f[2]] - room.vertices[f[0]]);
      samples[k].push_back({y, em.normal_world, total / S});
    }
  }
  // E_u's rays are all traced first, and their hits asked of the field afterwards in the order
  // of its grid cells: one point's rays scatter over the room, and asked as they were cast, each
  // query missed the caches (four fifths of the fit's time on room_a). Each point then sums its
  // rays in the order they were cast, as before.
  const int H = p.irradiance_rays;
  const int side = std::max(1, static_cast<int>(std::lround(std::sqrt(H))));
  const size_t rays = static_cast<size_t>(side) * static_cast<size_t>(side);
  std::vector<Eigen::Vector3f> hit_x(points.size() * rays), hit_n(points.size() * rays);
  std::vector<uint8_t> hit(points.size() * rays, 0);  // 1: a surface that is no emitter
  tbb::parallel_for(size_t{0}, points.size(), [&](size_t i) {
    Point& pt = points[i];
    pt.F.assign(set.emitters.size(), 0.0f);
    const Eigen::Vector3f origin = pt.x + 1e-3f * pt.n;
    for (size_t k = 0; k < samples.size(); ++k) {
      for (const AreaSample& s : samples[k]) {
        const Eigen::Vector3f d = s.y - pt.x;
        const float r2 = d.squaredNorm(), r = std::sqrt(r2);
        const float cos_x = pt.n.dot(d) / r, cos_e = -s.n.dot(d) / r;
        if (!(cos_x > 0 && cos_e > 0)) continue;
        const geometry::Ray ray{origin, d / r, 0.0f, r * (1 - 1e-3f)};
        if (scene.Occluded(ray)) continue;
        pt.F[k] += cos_x * cos_e / r2 * s.weight;
      }
    }
    // E_u by cosine-weighted directions (pdf cos / pi): E = pi / H * sum L, emitters left out.
    const Eigen::Vector3f a =
        std::abs(pt.n.x()) > 0.9f ? Eigen::Vector3f::UnitY() : Eigen::Vector3f::UnitX();
    const Eigen::Vector3f t1 = pt.n.cross(a).normalized(), t2 = pt.n.cross(t1);
    std::mt19937 local(static_cast<uint32_t>(p.seed * 7919 + i));
    std::uniform_real_distribution<float> u01(0, 1);
    for (int s = 0; s < side * side; ++s) {
      const float u1 = ((s % side) + u01(local)) / side, u2 = ((s / side) + u01(local)) / side;
      const float r = std::sqrt(u1), phi = 2 * static_cast<float>(M_PI) * u2;
      const Eigen::Vector3f d =
          (r * std::cos(phi) * t1 + r * std::sin(phi) * t2 + std::sqrt(1 - u1) * pt.n).normalized();
      const geometry::Hit h = scene.Intersect(geometry::Ray{origin, d, 0.0f, 1e30f});
      if (!h.valid() || set.triangle_emitter[h.prim_id] >= 0) continue;
      const size_t j = i * rays + static_cast<size_t>(s);
      hit_x[j] = origin + h.t * d;
      hit_n[j] = h.Ng.dot(d) > 0 ? Eigen::Vector3f(-h.Ng) : h.Ng;
      hit[j] = 1;
    }
  });
  // The hits by grid cell, each as one word: the cell's key (the 13 low bits of each index:
  // equal cells get equal keys, most neighbouring cells near ones) above the hit's index (24
  // bits; Validate bounds the rays). The order only decides the queries' locality, never their
  // answers. A miss has the top bit, and sorts last.
  constexpr int kIndexBits = 24;
  constexpr uint64_t kNoHit = uint64_t{1} << 63, kIndexMask = (uint64_t{1} << kIndexBits) - 1;
  std::vector<uint64_t> order(hit_x.size());
  const ModelGrid* grid = field.grid();
  size_t hit_count = 0;
  for (uint8_t h : hit) hit_count += h;
  tbb::parallel_for(tbb::blocked_range<size_t>(0, hit_x.size(), 4096), [&](const auto& r) {
    for (size_t j = r.begin(); j != r.end(); ++j) {
      uint64_t key = kNoHit;
      if (hit[j]) {
        key = 0;
        if (grid) {
          const ModelGrid::Cell c = grid->CellOf(hit_x[j].cast<double>());
          constexpr uint64_t kMask = (uint64_t{1} << 13) - 1;
          key = (((static_cast<uint64_t>(c.ix) & kMask) << 26) |
                 ((static_cast<uint64_t>(c.iy) & kMask) << 13) |
                 (static_cast<uint64_t>(c.iz) & kMask))
                << kIndexBits;
        }
      }
      order[j] = key | j;
    }
  });
  tbb::parallel_sort(order.begin(), order.end());
  order.resize(hit_count);  // the misses sorted last
  // Asked in groups of 64 in that order (PixelQuery::RunGroups), each group's candidates
  // gathered once: room_c's 298,285 hits in 39.4-39.9 ms against 56.5-57.1 one by one (the fit
  // 150 -> 130 ms, emitter_bench). A group spans about 20 cells (three hits a cell), so this is
  // far from the image tiles' gain; cells in Morton order instead gained 5 %, not kept.
  std::vector<uint32_t> by_cell(order.size());
  for (size_t o = 0; o < order.size(); ++o)
    by_cell[o] = static_cast<uint32_t>(order[o] & kIndexMask);
  constexpr float kNan = std::numeric_limits<float>::quiet_NaN();
  std::vector<Eigen::Vector3f> L_hit(hit_x.size(), Eigen::Vector3f::Constant(kNan));
  PixelQuery().RunGroups(field, hit_x.data(), hit_n.data(), hit_x.size(), by_cell.data(),
                         by_cell.size(), L_hit.data(), nullptr);
  // A saturated estimate only bounds the light from below (and near an emitter it is the
  // emitter's, blended in): the direction counts as one with no estimate (NaN).
  tbb::parallel_for(tbb::blocked_range<size_t>(0, by_cell.size(), 4096), [&](const auto& r) {
    for (size_t o = r.begin(); o != r.end(); ++o) {
      Eigen::Vector3f& L = L_hit[by_cell[o]];
      if (L.allFinite() && L.maxCoeff() < p.tau_max) {
        L = L.cwiseMax(0.0f);
      } else {
        L.setConstant(kNan);
      }
    }
  });
  tbb::parallel_for(size_t{0}, points.size(), [&](size_t i) {
    Point& pt = points[i];
    Eigen::Vector3f sum = Eigen::Vector3f::Zero();
    int found = 0, missing = 0;
    for (size_t s = 0; s < rays; ++s) {
      const size_t j = i * rays + s;
      if (!hit[j]) continue;
      if (std::isnan(L_hit[j].x())) {
        ++missing;
        continue;
      }
      sum += L_hit[j];
      ++found;
    }
    // A direction with no estimate (a spot the camera never saw) takes the mean of the others,
    // apart, so that the fit can scale it.
    const float to_E = static_cast<float>(M_PI) / static_cast<float>(rays);
    pt.E = to_E * sum;
    if (found > 0) {
      pt.E_unseen = to_E * static_cast<float>(missing) * sum / static_cast<float>(found);
    }
  });
  return points;
}

// (rho (E + sum_k F_k L_k) - pi L) / scale, with its derivatives: written out, since autodiff
// over a variable number of emitters costs most of the fit.
class PointResidual final : public ceres::CostFunction {
 public:
  PointResidual(double piL, double E, std::vector<double> F, double scale)
      : piL_(piL), E_(E), F_(std::move(F)), scale_(scale) {
    set_num_residuals(1);
    mutable_parameter_block_sizes()->push_back(1);
    for (size_t k = 0; k < F_.size(); ++k) mutable_parameter_block_sizes()->push_back(1);
  }
  bool Evaluate(double const* const* params, double* residual, double** jacobians) const override {
    const double rho = params[0][0];
    double irradiance = E_;
    for (size_t k = 0; k < F_.size(); ++k) irradiance += F_[k] * params[1 + k][0];
    residual[0] = (rho * irradiance - piL_) / scale_;
    if (jacobians) {
      if (jacobians[0]) jacobians[0][0] = irradiance / scale_;
      for (size_t k = 0; k < F_.size(); ++k) {
        if (jacobians[1 + k]) jacobians[1 + k][0] = rho * F_[k] / scale_;
      }
    }
    return true;
  }

 private:
  double piL_, E_;
  std::vector<double> F_;
  double scale_;
};

struct WeakPrior {
  WeakPrior(double target, double weight) : target(target), weight(weight) {}
  template <class T>
  bool operator()(const T* rho, T* r) const {
    r[0] = T(weight) * (rho[0] - T(target));
    return true;
  }
  double target, weight;
};

struct ChannelFit {
  std::vector<double> L, rel_sigma;
  std::map<int32_t, double> rho;
  double unseen_scale = 1;
  double rms = 0;
  std::string failure;  // Ceres's reason, where the solve gave nothing usable
};

// One channel: each fitted triangle's rho and each emitter's radiance.
ChannelFit SolveChannel(int ch, const std::vector<Point>& points, const EmitterFitParams& p,
                        const core::EmitterSet& set) {
  const size_t K = set.emitters.size();
  ChannelFit out;
  std::vector<double>& L = out.L;
  L.resize(K);
  out.rel_sigma.assign(K, 0.0);
  std::vector<bool> fitted(K);
  for (size_t k = 0; k < K; ++k) {
    L[k] = set.emitters[k].radiance_lower_rgb[ch];
    fitted[k] = (set.emitters[k].saturated_channels >> ch) & 1;  // a measured one stays
    if (!fitted[k]) continue;
    // Start above the bound rho <= 1 sets: the largest (pi L - E) / F over the points.
    double bound = L[k];
    for (const Point& pt : points) {
      if (pt.F[k] > 1e-4f) bound = std::max(bound, (M_PI * pt.L[ch] - pt.E[ch]) / pt.F[k]);
    }
    L[k] = std::max(L[k], 1.5 * bound);
  }
  // The directions with no estimate are scaled by the fit where they are a material share of
  // the points' light; elsewhere they keep the mean of the others.
  double seen = 0, unseen = 0;
  for (const Point& pt : points) seen += pt.E[ch], unseen += pt.E_unseen[ch];
  const bool fit_unseen = unseen > p.min_unseen_share * (seen + unseen);
  double& s = out.unseen_scale;
  // Each triangle's rho starts where it fits those radiances best (least squares).
  std::map<int32_t, std::pair<double, double>> moments;
  for (const Point& pt : points) {
    double g = pt.E[ch] + pt.E_unseen[ch];
    for (size_t k = 0; k < K; ++k) g += pt.F[k] * L[k];
    auto& m = moments[pt.rho_key];
    m.first += M_PI * pt.L[ch] * g;
    m.second += g * g;
  }
  std::map<int32_t, double>& rho = out.rho;
  for (const auto& [t, m] : moments) {
    rho[t] = m.second > 0 ? std::clamp(m.first / m.second, 0.02, 1.0) : p.rho_prior;
  }
  ceres::Problem problem;
  for (const Point& pt : points) {
    std::vector<double> F(K);
    double fixed = pt.E[ch];
    for (size_t k = 0; k < K; ++k) {
      F[k] = pt.F[k];
      if (!fitted[k]) fixed += F[k] * L[k], F[k] = 0;
    }
    const double piL = M_PI * pt.L[ch];
    std::vector<double*> blocks = {&rho[pt.rho_key]};
    for (size_t k = 0; k < K; ++k) blocks.push_back(&L[k]);
    if (fit_unseen) {
      F.push_back(pt.E_unseen[ch]);
      blocks.push_back(&s);
    } else {
      fixed += pt.E_unseen[ch];
    }
    problem.AddResidualBlock(new PointResidual(piL, fixed, F, piL + 0.01),
                             new ceres::CauchyLoss(p.cauchy_scale), blocks);
  }
  for (auto& [t, r] : rho) {
    problem.AddResidualBlock(new ceres::AutoDiffCostFunction<WeakPrior, 1, 1>(
                                 new WeakPrior(p.rho_prior, p.rho_prior_weight)),
                             nullptr, &r);
    problem.SetParameterLowerBound(&r, 0, 0.0);
    problem.SetParameterUpperBound(&r, 0, 1.0);
  }
  if (fit_unseen) {
    problem.AddResidualBlock(
        new ceres::AutoDiffCostFunction<WeakPrior, 1, 1>(new WeakPrior(1.0, p.rho_prior_weight)),
        nullptr, &s);
    problem.SetParameterLowerBound(&s, 0, 0.0);
    problem.SetParameterUpperBound(&s, 0, p.max_unseen_scale);
  }
  for (size_t k = 0; k < K; ++k) {
    if (!problem.HasParameterBlock(&L[k])) continue;
    if (!fitted[k]) {
      problem.SetParameterBlockConstant(&L[k]);
    } else {
      problem.SetParameterLowerBound(&L[k], 0, set.emitters[k].radiance_lower_rgb[ch]);
    }
  }
  ceres::Solver::Options opt;
  opt.max_num_iterations = 100;
  if (rho.size() + K + (fit_unseen ? 1 : 0) <= p.dense_parameters_max) {
    opt.linear_solver_type = ceres::DENSE_NORMAL_CHOLESKY;
  } else {
    opt.linear_solver_type = ceres::DENSE_SCHUR;
    auto ordering = std::make_shared<ceres::ParameterBlockOrdering>();
    for (auto& [t, r] : rho) ordering->AddElementToGroup(&r, 0);
    for (size_t k = 0; k < K; ++k) {
      if (problem.HasParameterBlock(&L[k])) ordering->AddElementToGroup(&L[k], 1);
    }
    if (fit_unseen) ordering->AddElementToGroup(&s, 1);
    opt.linear_solver_ordering = ordering;
  }
  opt.num_threads = 1;
  ceres::Solver::Summary summary;
  ceres::Solve(opt, &problem, &summary);
  if (!summary.IsSolutionUsable()) {
    // Nothing of it is an answer: the radiances go back to what was measured, no reflectance is
    // claimed, and every emitter is reported as not identified, with Ceres's reason.
    for (size_t k = 0; k < K; ++k) L[k] = set.emitters[k].radiance_lower_rgb[ch];
    out.rel_sigma.assign(K, std::numeric_limits<double>::infinity());
    out.rho.clear();
    out.unseen_scale = 1;
    out.failure = summary.message.empty() ? "no usable solution" : summary.message;
    return out;
  }
  // Uncertainty of each fitted radiance, from the curvature at the solution.
  std::vector<std::pair<const double*, const double*>> pairs;
  for (size_t k = 0; k < K; ++k) {
    if (fitted[k] && problem.HasParameterBlock(&L[k])) pairs.emplace_back(&L[k], &L[k]);
  }
  ceres::Covariance::Options copt;
  copt.algorithm_type = ceres::DENSE_SVD;
  copt.null_space_rank = -1;
  ceres::Covariance cov(copt);
  const bool have_cov = !pairs.empty() && cov.Compute(pairs, &problem);
  // The solve's cost is over scaled residuals; their spread sets the covariance's scale.
  const double dof = std::max<double>(
      1, static_cast<double>(points.size()) - rho.size() - K - (fit_unseen ? 1 : 0));
  const double sigma2 = 2 * summary.final_cost / dof;
  for (size_t k = 0; k < K; ++k) {
    if (!fitted[k]) continue;
    double var = std::numeric_limits<double>::infinity();
    if (have_cov && problem.HasParameterBlock(&L[k])) {
      cov.GetCovarianceBlock(&L[k], &L[k], &var);
      var *= sigma2;
    }
    out.rel_sigma[k] = std::sqrt(std::max(0.0, var)) / std::max(1e-9, L[k]);
  }
  out.rms = std::sqrt(2 * summary.final_cost / std::max<size_t>(1, points.size()));
  return out;
}

void CountUnexplained(const std::vector<Point>& points, const EmitterFitParams& p,
                      core::EmitterSet* set) {
  // Where: the points weighted by the light they lack, so that the many a little above the
  // margin (the noise of E_u) do not pull it from the few a missing emitter lights.
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  double lack = 0;
  for (const Point& pt : points) {
    double E = pt.E.mean();
    for (size_t k = 0; k < set->emitters.size(); ++k) {
      E += pt.F[k] * set->emitters[k].radiance_rgb.mean();
    }
    const double reflected = M_PI * pt.L.mean();
    if (reflected > p.unexplained_rho * E) {
      ++set->unexplained_points;
      const double w = reflected - E;
      sum += w * pt.x.cast<double>();
      lack += w;
    }
  }
  if (lack > 0) set->unexplained_centroid_world = (sum / lack).cast<float>();
  set->unexplained_light = static_cast<double>(set->unexplained_points) >
                           p.unexplained_share * static_cast<double>(points.size());
}

}  // namespace

core::EmitterSet FitEmitters(const core::TriangleMesh& room, const geometry::EmbreeScene& scene,
                             const IlluminationField& field, const EmitterFitParams& p) {
  Validate(p);
  const auto t0 = Clock::now();
  field.PrepareForQueries();  // E_u alone asks points * irradiance_rays times
  core::EmitterSet set;
  set.field_version = field.version();
  std::vector<uint32_t> measured;
  Detect(room, scene, field, p, &set, &measured);
  set.triangle_rho.assign(room.triangles.size(), Eigen::Vector3f::Constant(NAN));
  if (set.empty()) {
    set.fit_ms = MsSince(t0);
    return set;
  }
  const std::vector<int32_t> regions = PlanarRegions(room, p.region_normal_deg, p.region_plane_m);
  std::vector<Point> points = Measure(room, scene, field, p, set, measured, &regions);
  set.points = points.size();
  std::vector<double> rel_sigma(set.emitters.size(), 0.0);
  double rms = 0;
  std::string failure;  // the first channel whose solve failed
  for (auto& em : set.emitters) em.radiance_rgb = em.radiance_lower_rgb;
  if (points.size() >= 8) {
    // The channels are independent problems.
    ChannelFit fits[3];
    tbb::parallel_for(0, 3, [&](int ch) { fits[ch] = SolveChannel(ch, points, p, set); });
    for (int ch = 0; ch < 3; ++ch) {
      if (!fits[ch].failure.empty() && failure.empty()) {
        failure = "channel " + std::to_string(ch) + ": " + fits[ch].failure;
      }
      for (size_t k = 0; k < set.emitters.size(); ++k) {
        set.emitters[k].radiance_rgb[ch] = static_cast<float>(fits[ch].L[k]);
        rel_sigma[k] = std::max(rel_sigma[k], fits[ch].rel_sigma[k]);
      }
      for (size_t t = 0; t < regions.size(); ++t) {
        if (set.triangle_emitter[t] >= 0) continue;
        const auto it = fits[ch].rho.find(regions[t]);
        if (it != fits[ch].rho.end()) set.triangle_rho[t][ch] = static_cast<float>(it->second);
      }
      rms = std::max(rms, fits[ch].rms);
      set.unseen_scale_rgb[ch] = static_cast<float>(fits[ch].unseen_scale);
    }
  }
  // From here on a point's E is all the light the room gives it, the unseen directions scaled.
  double seen = 0, unseen = 0;
  for (Point& pt : points) {
    seen += pt.E.mean(), unseen += pt.E_unseen.mean();
    pt.E += pt.E_unseen.cwiseProduct(set.unseen_scale_rgb);
  }
  set.unseen_share = seen + unseen > 0 ? unseen / (seen + unseen) : 0.0;
  set.rms_relative_residual = rms;
  // How much each emitter's light matters to the points, at the one where it matters most.
  for (size_t k = 0; k < set.emitters.size(); ++k) {
    core::Emitter& em = set.emitters[k];
    for (const Point& pt : points) {
      const double own = pt.F[k] * em.radiance_rgb.mean();
      double total = pt.E.mean();
      for (size_t j = 0; j < set.emitters.size(); ++j)
        total += pt.F[j] * set.emitters[j].radiance_rgb.mean();
      if (total > 0) em.max_irradiance_share = std::max(em.max_irradiance_share, own / total);
    }
    em.relative_uncertainty = rel_sigma[k];
    const bool at_bound =
        (em.radiance_rgb - em.radiance_lower_rgb).maxCoeff() <= 1e-3f * em.radiance_rgb.maxCoeff();
    if (points.size() < 8) {
      em.why = "too few measured surfaces to fit anything";
    } else if (!failure.empty()) {
      em.why = "the solve failed (" + failure + ")";
    } else if (em.max_irradiance_share < p.min_irradiance_share) {
      em.why = "its light reaches no measured surface in a share that matters";
    } else if (at_bound) {
      em.why = "the fit leaves it at its lower bound";
    } else if (!(em.relative_uncertainty <= p.max_relative_uncertainty)) {
      em.why = "its radiance is uncertain beyond the limit";
    } else {
      em.identified = true;
    }
    if (!em.identified) em.radiance_rgb = em.radiance_lower_rgb;
  }
  CountUnexplained(points, p, &set);
  std::vector<float> r[3];
  for (const auto& t : set.triangle_rho) {
    if (!t.allFinite()) continue;
    for (int ch = 0; ch < 3; ++ch) r[ch].push_back(t[ch]);
  }
  for (int ch = 0; ch < 3; ++ch) {
    if (r[ch].empty()) continue;
    std::nth_element(r[ch].begin(), r[ch].begin() + r[ch].size() / 2, r[ch].end());
    set.median_rho[ch] = r[ch][r[ch].size() / 2];
  }
  set.fit_ms = MsSince(t0);
  return set;
}

}  // namespace relume::illum
