#include "lib/render/denoiser.h"

#include <cmath>

#include <tbb/parallel_for.h>
#include <opencv2/calib3d.hpp>

namespace relume::render {
namespace {

bool Active(const DifferentialImage& g, int v, int u) {
  return g.M.at<float>(v, u) > 0 || g.a.at<float>(v, u) > 0;
}

float Lum(const cv::Vec3f& c) {
  return 0.0722f * c[0] + 0.7152f * c[1] + 0.2126f * c[2];
}

}  // namespace

cv::Mat ATrousFilter(const cv::Mat& signal, const DifferentialImage& g, const ATrousParams& p,
                     const std::vector<bool>& skip_object, const cv::Mat* variance) {
  CV_Assert(signal.type() == CV_32FC3);
  const int w = signal.cols, h = signal.rows;
  auto skipped = [&](int v, int u) {
    const int id = g.object_id.at<int32_t>(v, u);
    return id >= 0 && id < static_cast<int>(skip_object.size()) && skip_object[id];
  };
  // The noise's variance per pixel: its samples' spread, averaged over the 5x5 neighbourhood of
  // the same surface (two samples alone say little), or, where that is unknown, the spread of
  // the signal itself over that neighbourhood.
  cv::Mat var(h, w, CV_32FC1, cv::Scalar(0));
  tbb::parallel_for(0, h, [&](int v) {
    for (int u = 0; u < w; ++u) {
      if (!Active(g, v, u)) continue;
      const int id = g.object_id.at<int32_t>(v, u);
      double s1 = 0, s2 = 0, known = 0;
      int n = 0, nk = 0;
      for (int j = -2; j <= 2; ++j) {
        for (int i = -2; i <= 2; ++i) {
          const int vv = v + j, uu = u + i;
          if (vv < 0 || uu < 0 || vv >= h || uu >= w || !Active(g, vv, uu) ||
              g.object_id.at<int32_t>(vv, uu) != id) {
            continue;
          }
          const double l = Lum(signal.at<cv::Vec3f>(vv, uu));
          s1 += l;
          s2 += l * l;
          ++n;
          const float vq = variance ? variance->at<float>(vv, uu) : -1.0f;
          if (vq >= 0) known += vq, ++nk;
        }
      }
      var.at<float>(v, u) = static_cast<float>(
          nk > 0 ? known / nk : (n > 1 ? std::max(0.0, (s2 - s1 * s1 / n) / (n - 1)) : 0.0));
    }
  });
  static const float kB3[5] = {1.0f / 16, 1.0f / 4, 3.0f / 8, 1.0f / 4, 1.0f / 16};
  cv::Mat cur = signal.clone(), next = signal.clone();
  cv::Mat var_next = var.clone();
  for (int it = 0; it < p.iterations; ++it) {
    const int step = 1 << it;
    tbb::parallel_for(0, h, [&](int v) {
      for (int u = 0; u < w; ++u) {
        if (!Active(g, v, u) || skipped(v, u)) continue;
        const cv::Vec3f cp = cur.at<cv::Vec3f>(v, u);
        const cv::Vec3f np = g.normal_world.at<cv::Vec3f>(v, u);
        const cv::Vec3f xp = g.position_world.at<cv::Vec3f>(v, u);
        const int idp = g.object_id.at<int32_t>(v, u);
        const float sc = p.sigma_color * std::sqrt(var.at<float>(v, u)) + 1e-6f;
        // Expected spacing of taps on a surface facing the camera: step pixels at this depth.
        const float spacing =
            std::max(1e-6f, step * g.depth_m.at<float>(v, u) / p.focal_px) * p.sigma_position;
        cv::Vec3f acc(0, 0, 0);
        float wsum = 0, vsum = 0;
        for (int j = -2; j <= 2; ++j) {
          const int vv = v + j * step;
          if (vv < 0 || vv >= h) continue;
          for (int i = -2; i <= 2; ++i) {
            const int uu = u + i * step;
            if (uu < 0 || uu >= w) continue;
            if (!Active(g, vv, uu) || g.object_id.at<int32_t>(vv, uu) != idp) continue;
            const cv::Vec3f cq = cur.at<cv::Vec3f>(vv, uu);
            const float dc = Lum(cp - cq);
            const cv::Vec3f dn = np - g.normal_world.at<cv::Vec3f>(vv, uu);
            const cv::Vec3f dx = xp - g.position_world.at<cv::Vec3f>(vv, uu);
            const float dist =
                std::sqrt(dx.dot(dx)) / (spacing * std::max(std::abs(i), std::abs(j)) + 1e-9f);
            const float wgt =
                kB3[i + 2] * kB3[j + 2] *
                std::exp(-dc * dc / (sc * sc) - dn.dot(dn) / (p.sigma_normal * p.sigma_normal) -
                         (i || j ? dist * dist : 0.0f));
            acc += wgt * cq;
            wsum += wgt;
            vsum += wgt * wgt * var.at<float>(vv, uu);
          }
        }
        next.at<cv::Vec3f>(v, u) = wsum > 0 ? acc / wsum : cp;
        // What is left of the noise after this pass: the next, coarser one stops at less.
        var_next.at<float>(v, u) = wsum > 0 ? vsum / (wsum * wsum) : var.at<float>(v, u);
      }
    });
    std::swap(cur, next);
    std::swap(var, var_next);
  }
  return cur;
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
  cv::Mat len(h, w, CV_32FC1, cv::Scalar(1));
  size_t active = 0, reused = 0;
  if (!history_.empty() && history_.size() == signal.size()) {
    const Eigen::Vector3d c_prev = camera_from_world_prev_.inverse().translation();
    const Eigen::Vector3d c_now = world_from_camera.translation();
    std::vector<float> cos_view_min(max_view_change_deg.size());
    for (size_t k = 0; k < cos_view_min.size(); ++k) {
      cos_view_min[k] = max_view_change_deg[k] > 0
                            ? static_cast<float>(std::cos(max_view_change_deg[k] * M_PI / 180.0))
                            : 2.0f;  // never
    }
    std::vector<cv::Point3f> pts;
    std::vector<cv::Point> where;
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
      std::vector<cv::Point2f> proj;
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
        len.at<float>(v, u) = l;
        ++reused;
      }
    }
  }
  last_reuse_ = active ? static_cast<double>(reused) / static_cast<double>(active) : 0.0;
  history_ = out.clone();
  history_len_ = len;
  history_var_ = out_var.clone();
  if (variance) *variance = out_var;
  depth_ = g.depth_m.clone();
  normal_ = g.normal_world.clone();
  object_ = g.object_id.clone();
  camera_from_world_prev_ = world_from_camera.inverse();
  return out;
}

}  // namespace relume::render
