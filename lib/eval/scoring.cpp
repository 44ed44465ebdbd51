#include "lib/eval/scoring.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <tbb/parallel_for.h>
#include <opencv2/imgproc.hpp>

namespace relume::eval {

cv::Mat RenderEstimate(const geometry::EmbreeScene& room, const geometry::PixelRayTable& rays,
                       const Eigen::Isometry3d& T, const core::RadianceField& field) {
  field.PrepareForQueries();
  const int w = rays.width(), h = rays.height();
  cv::Mat out(h, w, CV_32FC3, cv::Scalar::all(std::numeric_limits<float>::quiet_NaN()));
  const Eigen::Matrix3f R = T.linear().cast<float>();
  const Eigen::Vector3f o = T.translation().cast<float>();
  tbb::parallel_for(0, h, [&](int v) {
    for (int u = 0; u < w; ++u) {
      const geometry::Ray r{o, R * rays.Direction(u, v), 0.0f, 1e30f};
      const geometry::Hit hit = room.Intersect(r);
      if (!hit.valid()) continue;
      const Eigen::Vector3f n = hit.Ng.dot(r.direction) > 0 ? Eigen::Vector3f(-hit.Ng) : hit.Ng;
      Eigen::Vector3f L;
      if (field.Query(o + hit.t * r.direction, n, &L) && L.allFinite()) {
        out.at<cv::Vec3f>(v, u) = {L.z(), L.y(), L.x()};
      }
    }
  });
  return out;
}

EstimateScore ScoreEstimate(const cv::Mat& est, const cv::Mat& truth) {
  CV_Assert(est.type() == CV_32FC3 && truth.type() == CV_32FC3 && est.size() == truth.size());
  EstimateScore s;
  double sq = 0;
  size_t covered = 0;
  // Per channel (BGR): sums of e^2, e t and t^2, so that the best gain and its residual come in
  // one pass: g = sum(e t) / sum(e^2), sum((g e - t)^2) = sum(t^2) - sum(e t)^2 / sum(e^2).
  double ee[3] = {0, 0, 0}, et[3] = {0, 0, 0}, tt[3] = {0, 0, 0};
  for (int v = 0; v < est.rows; ++v) {
    for (int u = 0; u < est.cols; ++u) {
      const cv::Vec3f g = truth.at<cv::Vec3f>(v, u);
      if (!(std::max({g[0], g[1], g[2]}) < 1.0f)) continue;
      ++s.pixels;
      const cv::Vec3f e = est.at<cv::Vec3f>(v, u);
      if (!(std::isfinite(e[0]) && std::isfinite(e[1]) && std::isfinite(e[2]))) continue;
      ++covered;
      for (int k = 0; k < 3; ++k) {
        const double ek = e[k], gk = g[k];
        sq += (ek - gk) * (ek - gk);
        ee[k] += ek * ek;
        et[k] += ek * gk;
        tt[k] += gk * gk;
      }
    }
  }
  s.coverage = s.pixels ? static_cast<double>(covered) / s.pixels : 0.0;
  if (covered == 0) {
    s.rmse = s.psnr = s.psnr_aligned = std::numeric_limits<double>::quiet_NaN();
    return s;
  }
  s.rmse = std::sqrt(sq / (3.0 * covered));
  s.psnr = 20 * std::log10(1.0 / std::max(1e-12, s.rmse));
  double sq_aligned = 0;
  for (int k = 0; k < 3; ++k) {
    const double gain = ee[k] > 0 ? et[k] / ee[k] : 1.0;
    s.aligned_gain_rgb[2 - k] = gain;
    sq_aligned += std::max(0.0, tt[k] - 2 * gain * et[k] + gain * gain * ee[k]);
  }
  s.psnr_aligned = 20 * std::log10(1.0 / std::max(1e-12, std::sqrt(sq_aligned / (3.0 * covered))));
  return s;
}

cv::Mat ChangedMask(const cv::Mat& ar, const cv::Mat& real) {
  CV_Assert(ar.type() == CV_8UC3 && real.type() == CV_8UC3 && ar.size() == real.size());
  cv::Mat diff;
  cv::absdiff(ar, real, diff);
  std::vector<cv::Mat> ch;
  cv::split(diff, ch);
  cv::Mat m = cv::max(cv::max(ch[0], ch[1]), ch[2]);
  m.convertTo(m, CV_32F);
  cv::Mat blurred;
  cv::GaussianBlur(m, blurred, cv::Size(9, 9), 0);
  return blurred > 3.0;
}

namespace {
double Psnr(const cv::Mat& a, const cv::Mat& b, const cv::Mat& mask) {
  double sq = 0;
  size_t n = 0;
  for (int v = 0; v < a.rows; ++v) {
    for (int u = 0; u < a.cols; ++u) {
      if (!mask.empty() && !mask.at<uint8_t>(v, u)) continue;
      const cv::Vec3b p = a.at<cv::Vec3b>(v, u), q = b.at<cv::Vec3b>(v, u);
      for (int k = 0; k < 3; ++k) sq += std::pow(static_cast<double>(p[k]) - q[k], 2);
      n += 3;
    }
  }
  if (n == 0) return std::numeric_limits<double>::quiet_NaN();
  const double mse = sq / n;
  return mse > 0 ? 10 * std::log10(255.0 * 255.0 / mse) : 99.0;
}
}  // namespace

ArScore ScoreAr(const cv::Mat& composite, const cv::Mat& ar, const cv::Mat& real) {
  CV_Assert(composite.type() == CV_8UC3 && composite.size() == ar.size());
  ArScore s;
  const cv::Mat changed = ChangedMask(ar, real);
  s.changed_pixels = static_cast<size_t>(cv::countNonZero(changed));
  s.psnr_all = Psnr(composite, ar, cv::Mat());
  s.psnr_changed = Psnr(composite, ar, changed);
  return s;
}

cv::Mat ErrorHeatMap(const cv::Mat& est, const cv::Mat& truth, double max_error) {
  cv::Mat e8(est.size(), CV_8UC1, cv::Scalar(0));
  cv::Mat none(est.size(), CV_8UC1, cv::Scalar(0)), sat(est.size(), CV_8UC1, cv::Scalar(0));
  for (int v = 0; v < est.rows; ++v) {
    for (int u = 0; u < est.cols; ++u) {
      const cv::Vec3f g = truth.at<cv::Vec3f>(v, u), x = est.at<cv::Vec3f>(v, u);
      if (!(std::max({g[0], g[1], g[2]}) < 1.0f)) {
        sat.at<uint8_t>(v, u) = 255;
        continue;
      }
      if (!(std::isfinite(x[0]) && std::isfinite(x[1]) && std::isfinite(x[2]))) {
        none.at<uint8_t>(v, u) = 255;
        continue;
      }
      const double d =
          std::max({std::abs(x[0] - g[0]), std::abs(x[1] - g[1]), std::abs(x[2] - g[2])});
      e8.at<uint8_t>(v, u) = static_cast<uint8_t>(std::clamp(255.0 * d / max_error, 0.0, 255.0));
    }
  }
  cv::Mat heat;
  cv::applyColorMap(e8, heat, cv::COLORMAP_INFERNO);
  heat.setTo(cv::Scalar(0, 0, 0), sat);
  heat.setTo(cv::Scalar(128, 128, 128), none);
  return heat;
}

}  // namespace relume::eval
