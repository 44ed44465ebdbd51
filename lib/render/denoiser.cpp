#include "lib/render/denoiser.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <stdexcept>
#include <string>

#include <tbb/parallel_for.h>
#include <opencv2/calib3d.hpp>

#include "lib/illum/weight_exp.h"

namespace relume::render {
namespace {

bool Active(const DifferentialImage& g, int v, int u) {
  return g.M.at<float>(v, u) > 0 || g.a.at<float>(v, u) > 0;
}

float Lum(const cv::Vec3f& c) {
  return 0.0722f * c[0] + 0.7152f * c[1] + 0.2126f * c[2];
}

// No surface has this id: a tap on it is never taken.
constexpr int32_t kNotActive = INT32_MIN;

// The filter's inputs over the active pixels' bounding box, one plane per quantity, so that a
// vector of neighbouring pixels loads each with one instruction. Each row is padded on both
// sides with pad inactive pixels, as far as any tap reaches, so that no tap needs a bounds test.
struct Guides {
  int w = 0, h = 0, pad = 0, stride = 0;
  std::vector<float> n[3], x[3], depth_m;
  std::vector<int32_t> id;        // the surface's (object k, -1 the room); kNotActive: none
  std::vector<uint8_t> filtered;  // active, and its object not skipped
  size_t At(int v, int u) const { return static_cast<size_t>(v) * stride + pad + u; }
};

// The signal one pass reads or writes: colour, its noise variance, its luminance.
struct Signal {
  std::vector<float> c[3], var, lum;
  explicit Signal(size_t n) {
    for (auto& p : c) p.assign(n, 0.0f);
    var.assign(n, 0.0f);
    lum.assign(n, 0.0f);
  }
};

// One pass's constants: its tap spacing, the B3-spline weights, each tap's ring (distance in
// tap spacings).
struct Pass {
  int step = 1;
  float b3[5][5], ring[5][5];
  float sigma_color, inv_sigma_normal2, sigma_position, focal_px;
};

// The vectors a row is filtered in (GCC vectors; compiled for the widest the CPU has), and the
// widest of them, in lanes. Declared here, not in the template that uses them: GCC drops a
// dependent vector_size from a template argument.
typedef float F4 __attribute__((vector_size(16)));
typedef int32_t I4 __attribute__((vector_size(16)));
typedef float F8 __attribute__((vector_size(32)));
typedef int32_t I8 __attribute__((vector_size(32)));
template <class F>
struct LanesOf;
template <>
struct LanesOf<F4> {
  using I = I4;
};
template <>
struct LanesOf<F8> {
  using I = I8;
};
constexpr int kMaxLanes = 8;

template <class V, class T>
[[gnu::always_inline]] inline V LaneLoad(const T* p) {
  V v;
  std::memcpy(&v, p, sizeof(V));
  return v;
}

// One a-trous pass over row v: every filtered pixel's weighted mean of its 25 taps (on its own
// surface), and what is left of its noise, kLanes pixels at a time. F: a GCC vector of floats;
// the exponential is ExpNonPositiveFloat.
template <class F>
[[gnu::always_inline]] inline void FilterRow(const Guides& g, const Signal& cur, Signal* next,
                                             const Pass& ps, int v) {
  constexpr int kLanes = sizeof(F) / sizeof(float);
  static_assert(kLanes <= kMaxLanes);
  using I = typename LanesOf<F>::I;
  const int w = g.w, h = g.h, step = ps.step;
  for (int u0 = 0; u0 < w; u0 += kLanes) {
    const size_t i = g.At(v, u0);
    bool any = false;
    for (int l = 0; l < kLanes; ++l) any |= g.filtered[i + l] != 0;
    if (!any) continue;
    float inv_sc2_l[kLanes], spacing_l[kLanes];
    for (int l = 0; l < kLanes; ++l) {
      const float sc = ps.sigma_color * std::sqrt(cur.var[i + l]) + 1e-6f;
      inv_sc2_l[l] = 1.0f / (sc * sc);
      // Expected spacing of taps on a surface facing the camera: step pixels at this depth.
      spacing_l[l] = std::max(1e-6f, step * g.depth_m[i + l] / ps.focal_px) * ps.sigma_position;
    }
    const F inv_sc2 = LaneLoad<F>(inv_sc2_l), spacing = LaneLoad<F>(spacing_l);
    const F lp = LaneLoad<F>(&cur.lum[i]);
    const I idp = LaneLoad<I>(&g.id[i]);
    F np[3], xp[3];
    for (int a = 0; a < 3; ++a) np[a] = LaneLoad<F>(&g.n[a][i]), xp[a] = LaneLoad<F>(&g.x[a][i]);
    F acc[3] = {}, wsum = {}, vsum = {};
    for (int j = -2; j <= 2; ++j) {
      const int vv = v + j * step;
      if (vv < 0 || vv >= h) continue;
      for (int k = -2; k <= 2; ++k) {
        const int off = k * step;
        if (off <= -w || off >= w) continue;  // no pixel of the box there
        const size_t q = g.At(vv, u0 + off);
        const F dc = lp - LaneLoad<F>(&cur.lum[q]);
        F dn2 = {}, dx2 = {};
        for (int a = 0; a < 3; ++a) {
          const F dn = np[a] - LaneLoad<F>(&g.n[a][q]);
          const F dx = xp[a] - LaneLoad<F>(&g.x[a][q]);
          dn2 += dn * dn;
          dx2 += dx * dx;
        }
        F arg = -dc * dc * inv_sc2 - dn2 * ps.inv_sigma_normal2;
        if (j || k) {
          const F sp = spacing * ps.ring[j + 2][k + 2] + 1e-9f;
          arg -= dx2 / (sp * sp);
        }
        F wgt = illum::ExpNonPositiveFloat(arg) * ps.b3[j + 2][k + 2];
        wgt = illum::SelectLanes(LaneLoad<I>(&g.id[q]) == idp, wgt, F{});
        for (int a = 0; a < 3; ++a) acc[a] += wgt * LaneLoad<F>(&cur.c[a][q]);
        wsum += wgt;
        vsum += wgt * wgt * LaneLoad<F>(&cur.var[q]);
      }
    }
    for (int l = 0; l < kLanes && u0 + l < w; ++l) {
      if (!g.filtered[i + l]) continue;
      const float ws = wsum[l];
      for (int a = 0; a < 3; ++a) next->c[a][i + l] = ws > 0 ? acc[a][l] / ws : cur.c[a][i + l];
      // What is left of the noise after this pass: the next, coarser one stops at less.
      next->var[i + l] = ws > 0 ? vsum[l] / (ws * ws) : cur.var[i + l];
      next->lum[i + l] = Lum({next->c[0][i + l], next->c[1][i + l], next->c[2][i + l]});
    }
  }
}

void FilterRowSse2(const Guides& g, const Signal& cur, Signal* next, const Pass& ps, int v) {
  FilterRow<F4>(g, cur, next, ps, v);
}
#if defined(__x86_64__)
[[gnu::target("avx2,avx")]] void FilterRowAvx2(const Guides& g, const Signal& cur, Signal* next,
                                               const Pass& ps, int v) {
  FilterRow<F8>(g, cur, next, ps, v);
}
#endif

using FilterRowFn = void (*)(const Guides&, const Signal&, Signal*, const Pass&, int);
FilterRowFn FilterRowOf(int lanes) {
#if defined(__x86_64__)
  if (lanes == 8) return FilterRowAvx2;
#endif
  return FilterRowSse2;
}

// The active pixels' bounding box; empty when none is active. A tap outside it would meet an
// inactive pixel, so the filter never needs to look there.
cv::Rect ActiveBox(const DifferentialImage& g) {
  int u0 = g.M.cols, u1 = 0, v0 = g.M.rows, v1 = 0;
  for (int v = 0; v < g.M.rows; ++v) {
    for (int u = 0; u < g.M.cols; ++u) {
      if (!Active(g, v, u)) continue;
      u0 = std::min(u0, u), u1 = std::max(u1, u + 1);
      v0 = std::min(v0, v), v1 = std::max(v1, v + 1);
    }
  }
  return u1 > u0 ? cv::Rect(u0, v0, u1 - u0, v1 - v0) : cv::Rect();
}

}  // namespace

int ATrousWidestLanes() {
#if defined(__x86_64__)
  static const bool avx2 = __builtin_cpu_supports("avx2");
  return avx2 ? 8 : 4;
#else
  return 4;
#endif
}

cv::Mat ATrousFilter(const cv::Mat& signal, const DifferentialImage& g, const ATrousParams& p,
                     const std::vector<bool>& skip_object, const cv::Mat* variance) {
  return ATrousFilterInLanes(ATrousWidestLanes(), signal, g, p, skip_object, variance);
}

cv::Mat ATrousFilterInLanes(int lanes, const cv::Mat& signal, const DifferentialImage& g,
                            const ATrousParams& p, const std::vector<bool>& skip_object,
                            const cv::Mat* variance) {
  CV_Assert(signal.type() == CV_32FC3);
  if (lanes != 4 && !(lanes == 8 && ATrousWidestLanes() == 8)) {
    throw std::invalid_argument("ATrousFilterInLanes: this CPU has no " + std::to_string(lanes) +
                                "-lane kernel");
  }
  cv::Mat out = signal.clone();
  const cv::Rect box = ActiveBox(g);
  if (box.empty()) return out;
  Guides gd;
  gd.w = box.width, gd.h = box.height;
  const int w = gd.w, h = gd.h;
  // The farthest tap of the last pass, within the box.
  const int reach = std::min(2 << std::clamp(p.iterations - 1, 0, 20), w);
  gd.pad = reach + kMaxLanes;
  gd.stride = w + 2 * gd.pad;
  const size_t n = static_cast<size_t>(gd.stride) * h;
  for (int a = 0; a < 3; ++a) gd.n[a].assign(n, 0.0f), gd.x[a].assign(n, 0.0f);
  gd.depth_m.assign(n, 0.0f);
  gd.id.assign(n, kNotActive);
  gd.filtered.assign(n, 0);
  Signal cur(n);
  std::vector<float> known(n, -1.0f);
  tbb::parallel_for(0, h, [&](int v) {
    for (int u = 0; u < w; ++u) {
      const int gv = v + box.y, gu = u + box.x;
      const size_t i = gd.At(v, u);
      const cv::Vec3f nw = g.normal_world.at<cv::Vec3f>(gv, gu);
      const cv::Vec3f xw = g.position_world.at<cv::Vec3f>(gv, gu);
      const cv::Vec3f c = signal.at<cv::Vec3f>(gv, gu);
      for (int a = 0; a < 3; ++a) gd.n[a][i] = nw[a], gd.x[a][i] = xw[a], cur.c[a][i] = c[a];
      gd.depth_m[i] = g.depth_m.at<float>(gv, gu);
      const int32_t id = g.object_id.at<int32_t>(gv, gu);
      const bool active = Active(g, gv, gu);
      gd.id[i] = active ? id : kNotActive;
      gd.filtered[i] =
          active && !(id >= 0 && id < static_cast<int>(skip_object.size()) && skip_object[id]);
      cur.lum[i] = Lum(c);
      if (variance) known[i] = variance->at<float>(gv, gu);
    }
  });
  // The noise's variance per pixel: its samples' spread, averaged over the 5x5 neighbourhood of
  // the same surface (two samples alone say little), or, where that is unknown, the spread of
  // the signal itself over that neighbourhood.
  tbb::parallel_for(0, h, [&](int v) {
    for (int u = 0; u < w; ++u) {
      const size_t i = gd.At(v, u);
      const int32_t id = gd.id[i];
      if (id == kNotActive) continue;
      double s1 = 0, s2 = 0, sum_known = 0;
      int count = 0, nk = 0;
      for (int vv = std::max(0, v - 2); vv <= std::min(h - 1, v + 2); ++vv) {
        for (int uu = std::max(0, u - 2); uu <= std::min(w - 1, u + 2); ++uu) {
          const size_t q = gd.At(vv, uu);
          if (gd.id[q] != id) continue;
          const double l = cur.lum[q];
          s1 += l;
          s2 += l * l;
          ++count;
          if (known[q] >= 0) sum_known += known[q], ++nk;
        }
      }
      cur.var[i] = static_cast<float>(
          nk > 0 ? sum_known / nk
                 : (count > 1 ? std::max(0.0, (s2 - s1 * s1 / count) / (count - 1)) : 0.0));
    }
  });
  Signal next = cur;
  Pass ps;
  static const float kB3[5] = {1.0f / 16, 1.0f / 4, 3.0f / 8, 1.0f / 4, 1.0f / 16};
  for (int j = 0; j < 5; ++j) {
    for (int k = 0; k < 5; ++k) {
      ps.b3[j][k] = kB3[k] * kB3[j];
      ps.ring[j][k] = static_cast<float>(std::max(std::abs(j - 2), std::abs(k - 2)));
    }
  }
  ps.sigma_color = p.sigma_color;
  ps.inv_sigma_normal2 = 1.0f / (p.sigma_normal * p.sigma_normal);
  ps.sigma_position = p.sigma_position;
  ps.focal_px = p.focal_px;
  const FilterRowFn filter_row = FilterRowOf(lanes);
  for (int it = 0; it < p.iterations; ++it) {
    ps.step = 1 << it;
    tbb::parallel_for(0, h, [&](int v) { filter_row(gd, cur, &next, ps, v); });
    std::swap(cur, next);
  }
  for (int v = 0; v < h; ++v) {
    for (int u = 0; u < w; ++u) {
      const size_t i = gd.At(v, u);
      if (!gd.filtered[i]) continue;
      out.at<cv::Vec3f>(v + box.y, u + box.x) = {cur.c[0][i], cur.c[1][i], cur.c[2][i]};
    }
  }
  return out;
}

cv::Mat TemporalAccumulator::Accumulate(const cv::Mat& signal, const DifferentialImage& g,
                                        const core::CameraIntrinsics& K,
                                        const Eigen::Isometry3d& world_from_camera,
                                        const std::vector<float>& max_view_change_deg,
                                        cv::Mat* variance) {
  const int w = signal.cols, h = signal.rows;
  cv::Mat out = signal.clone();
  cv::Mat out_var =
      g.variance.empty() ? cv::Mat(h, w, CV_32FC1, cv::Scalar(-1)) : g.variance.clone();
  len_.create(h, w, CV_32FC1);
  len_.setTo(cv::Scalar(1));
  size_t active = 0, reused = 0;
  if (has_history_ && history_.size() == signal.size()) {
    const Eigen::Vector3d c_prev = camera_from_world_prev_.inverse().translation();
    const Eigen::Vector3d c_now = world_from_camera.translation();
    std::vector<float> cos_view_min(max_view_change_deg.size());
    for (size_t k = 0; k < cos_view_min.size(); ++k) {
      cos_view_min[k] = max_view_change_deg[k] > 0
                            ? static_cast<float>(std::cos(max_view_change_deg[k] * M_PI / 180.0))
                            : 2.0f;  // never
    }
    std::vector<cv::Point3f>& pts = pts_;
    std::vector<cv::Point>& where = where_;
    pts.clear();
    where.clear();
    for (int v = 0; v < h; ++v) {
      for (int u = 0; u < w; ++u) {
        if (!Active(g, v, u) || g.object_id.at<int32_t>(v, u) < -1) continue;
        const cv::Vec3f x = g.position_world.at<cv::Vec3f>(v, u);
        const Eigen::Vector3d pc = camera_from_world_prev_ * Eigen::Vector3d(x[0], x[1], x[2]);
        pts.emplace_back(static_cast<float>(pc.x()), static_cast<float>(pc.y()),
                         static_cast<float>(pc.z()));
        where.emplace_back(u, v);
      }
    }
    active = pts.size();
    if (!pts.empty()) {
      const cv::Matx33d Km(K.fx, 0, K.cx, 0, K.fy, K.cy, 0, 0, 1);
      std::vector<cv::Point2f>& proj = proj_;
      cv::projectPoints(pts, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), Km, K.distortion, proj);
      for (size_t i = 0; i < pts.size(); ++i) {
        if (!(pts[i].z > 1e-4f)) continue;
        const int qu = static_cast<int>(std::lround(proj[i].x));
        const int qv = static_cast<int>(std::lround(proj[i].y));
        if (qu < 0 || qv < 0 || qu >= w || qv >= h) continue;
        const int u = where[i].x, v = where[i].y;
        if (object_.at<int32_t>(qv, qu) != g.object_id.at<int32_t>(v, u)) continue;
        const float d_prev = depth_.at<float>(qv, qu);
        if (!(std::abs(d_prev - pts[i].z) <= params_.depth_tolerance_rel * pts[i].z)) continue;
        const cv::Vec3f n0 = normal_.at<cv::Vec3f>(qv, qu), n1 = g.normal_world.at<cv::Vec3f>(v, u);
        if (n0.dot(n1) < params_.normal_cos_min) continue;
        // What a specular surface shows depends on where it is seen from.
        const int id = g.object_id.at<int32_t>(v, u);
        if (id >= 0 && static_cast<size_t>(id) < cos_view_min.size() && cos_view_min[id] > -1.0f) {
          const cv::Vec3f xw = g.position_world.at<cv::Vec3f>(v, u);
          const Eigen::Vector3d x(xw[0], xw[1], xw[2]);
          const double c = (c_prev - x).normalized().dot((c_now - x).normalized());
          if (!(c >= cos_view_min[id])) continue;
        }
        const float l = history_len_.at<float>(qv, qu) + 1.0f;
        const float alpha = std::max(params_.alpha_min, 1.0f / l);
        out.at<cv::Vec3f>(v, u) =
            alpha * signal.at<cv::Vec3f>(v, u) + (1.0f - alpha) * history_.at<cv::Vec3f>(qv, qu);
        const float vs = out_var.at<float>(v, u), vh = history_var_.at<float>(qv, qu);
        out_var.at<float>(v, u) =
            vs >= 0 && vh >= 0 ? alpha * alpha * vs + (1 - alpha) * (1 - alpha) * vh : -1.0f;
        len_.at<float>(v, u) = l;
        ++reused;
      }
    }
  }
  last_reuse_ = active ? static_cast<double>(reused) / static_cast<double>(active) : 0.0;
  out.copyTo(history_);
  cv::swap(history_len_, len_);
  out_var.copyTo(history_var_);
  if (variance) *variance = out_var;
  g.depth_m.copyTo(depth_);
  g.normal_world.copyTo(normal_);
  g.object_id.copyTo(object_);
  has_history_ = true;
  camera_from_world_prev_ = world_from_camera.inverse();
  return out;
}

}  // namespace relume::render
