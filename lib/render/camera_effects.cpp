#include "lib/render/camera_effects.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

#include <tbb/parallel_for.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

namespace relume::render {

void Validate(const CameraEffectsParams& p) {
  auto need = [](bool ok, const char* name, const char* what) {
    if (!ok) throw std::invalid_argument(std::string(name) + ": " + what);
  };
  auto finite_nonneg = [&](double v, const char* name) {
    need(std::isfinite(v) && v >= 0, name, "must be finite and >= 0");
  };
  need(p.ae_rate >= 0 && p.ae_rate <= 1, "ae_rate", "must be in [0, 1]");
  need(std::isfinite(p.ae_target) && p.ae_target > 0 && p.ae_target < 1, "ae_target",
       "must be in (0, 1)");
  need(
      p.ae_min_gain > 0 && p.ae_min_gain <= 1 && p.ae_max_gain >= 1 && std::isfinite(p.ae_max_gain),
      "ae_min_gain", "needs 0 < ae_min_gain <= 1 <= ae_max_gain");
  need(std::isfinite(p.wb_drift) && p.wb_drift >= 0 && p.wb_drift < 1, "wb_drift",
       "must be in [0, 1)");
  need(std::isfinite(p.wb_period_frames) && p.wb_period_frames > 0, "wb_period_frames",
       "must be > 0");
  need(std::isfinite(p.depth_offset_m), "depth_offset_m", "must be finite");
  need(std::isfinite(p.depth_offset_deg), "depth_offset_deg", "must be finite");
  need(std::isfinite(p.depth_delay_s), "depth_delay_s", "must be finite");
  finite_nonneg(p.depth_noise, "depth_noise");
  finite_nonneg(p.depth_step, "depth_step");
  finite_nonneg(p.edge_hole_m, "edge_hole_m");
  finite_nonneg(p.dark_hole_level, "dark_hole_level");
  finite_nonneg(p.pose_drift_m, "pose_drift_m");
  finite_nonneg(p.pose_drift_deg, "pose_drift_deg");
  finite_nonneg(p.pose_jitter_m, "pose_jitter_m");
  finite_nonneg(p.pose_jitter_deg, "pose_jitter_deg");
  need(std::isfinite(p.vignetting) && p.vignetting >= 0 && p.vignetting < 1, "vignetting",
       "must be in [0, 1)");
  need(p.jpeg_quality >= 0 && p.jpeg_quality <= 100, "jpeg_quality", "must be in [0, 100]");
}

double Vignetting(double vignetting, const core::CameraIntrinsics& k, double u, double v) {
  const double half_diagonal2 = 0.25 * (double(k.width) * k.width + double(k.height) * k.height);
  const double du = u - k.cx, dv = v - k.cy;
  return 1 - vignetting * std::min(1.0, (du * du + dv * dv) / half_diagonal2);
}

void ApplyVignetting(double vignetting, const core::CameraIntrinsics& k, cv::Mat* radiance_bgr) {
  if (vignetting == 0) return;
  tbb::parallel_for(0, radiance_bgr->rows, [&](int v) {
    auto* px = radiance_bgr->ptr<cv::Vec3f>(v);
    for (int u = 0; u < radiance_bgr->cols; ++u) {
      px[u] *= static_cast<float>(Vignetting(vignetting, k, u, v));
    }
  });
}

namespace {

// A generator of its own for each (seed, frame, stream): effects do not depend on the order in
// which frames or pixels are processed.
std::mt19937_64 Stream(uint64_t seed, int64_t frame, uint64_t stream) {
  std::seed_seq s{seed, static_cast<uint64_t>(frame), stream};
  return std::mt19937_64(s);
}

Eigen::Isometry3d SmallMotion(const Eigen::Vector3d& t_m, const Eigen::Vector3d& r_rad) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  const double a = r_rad.norm();
  if (a > 0) T.linear() = Eigen::AngleAxisd(a, r_rad / a).toRotationMatrix();
  T.translation() = t_m;
  return T;
}

}  // namespace

CameraEffects::CameraEffects(const CameraEffectsParams& p) : p_(p), pose_rng_(p.seed) {
  Validate(p);
}

bool CameraEffects::any_colour() const {
  return p_.ae_rate > 0 || p_.wb_drift > 0 || p_.vignetting > 0 || p_.jpeg_quality > 0;
}
bool CameraEffects::any_depth() const {
  return p_.depth_offset_m != 0 || p_.depth_offset_deg != 0 || p_.depth_delay_s != 0 ||
         p_.depth_noise > 0 || p_.depth_step > 0 || p_.edge_hole_m > 0 || p_.dark_hole_level > 0;
}
bool CameraEffects::any_pose() const {
  return p_.pose_drift_m > 0 || p_.pose_drift_deg > 0 || p_.pose_jitter_m > 0 ||
         p_.pose_jitter_deg > 0;
}

Eigen::Vector3d CameraEffects::NextGain(const cv::Mat& radiance_bgr, double exposure,
                                        int64_t frame) {
  const double s =
      p_.wb_drift * std::sin(2 * M_PI * static_cast<double>(frame) / p_.wb_period_frames);
  const Eigen::Vector3d wb(1 + s, 1, 1 - s);
  const Eigen::Vector3d gain = ae_gain_ * wb;
  if (p_.ae_rate > 0) {
    // The meter reads this frame as exposed, clipped as the sensor clips it.
    double sum = 0;
    size_t n = 0;
    for (int v = 0; v < radiance_bgr.rows; v += 2) {
      const auto* row = radiance_bgr.ptr<cv::Vec3f>(v);
      for (int u = 0; u < radiance_bgr.cols; u += 2) {
        const cv::Vec3f L = row[u];
        const double Y =
            0.0722 * L[0] * gain[2] + 0.7152 * L[1] * gain[1] + 0.2126 * L[2] * gain[0];
        if (std::isfinite(Y)) {
          sum += std::min(1.0, exposure * Y);
          ++n;
        }
      }
    }
    const double mean = n ? sum / static_cast<double>(n) : 0;
    if (mean > 0) {
      const double wanted = ae_gain_ * p_.ae_target / mean;
      ae_gain_ *= std::pow(wanted / ae_gain_, p_.ae_rate);
      ae_gain_ = std::clamp(ae_gain_, p_.ae_min_gain, p_.ae_max_gain);
    }
  }
  return gain;
}

cv::Mat CameraEffects::Encode(const cv::Mat& radiance_bgr, const core::CameraCalibration& calib,
                              const Eigen::Vector3d& gain_rgb) const {
  cv::Mat codes(radiance_bgr.size(), CV_8UC3);
  const float g[3] = {static_cast<float>(calib.exposure * gain_rgb[2]),
                      static_cast<float>(calib.exposure * gain_rgb[1]),
                      static_cast<float>(calib.exposure * gain_rgb[0])};
  tbb::parallel_for(0, radiance_bgr.rows, [&](int v) {
    const auto* in = radiance_bgr.ptr<cv::Vec3f>(v);
    auto* out = codes.ptr<cv::Vec3b>(v);
    for (int u = 0; u < radiance_bgr.cols; ++u) {
      const float V = static_cast<float>(Vignetting(p_.vignetting, calib.intrinsics, u, v));
      for (int c = 0; c < 3; ++c) out[u][c] = calib.response.ToCode(in[u][c] * g[c] * V);
    }
  });
  if (p_.jpeg_quality > 0) {
    std::vector<uchar> buf;
    cv::imencode(".jpg", codes, buf, {cv::IMWRITE_JPEG_QUALITY, p_.jpeg_quality});
    codes = cv::imdecode(buf, cv::IMREAD_COLOR);
  }
  return codes;
}

Eigen::Isometry3d CameraEffects::ColorFromDepth() const {
  return SmallMotion(Eigen::Vector3d(p_.depth_offset_m, 0, 0),
                     Eigen::Vector3d(0, p_.depth_offset_deg * M_PI / 180, 0));
}

cv::Mat CameraEffects::Depth(const geometry::EmbreeScene& room, const geometry::PixelRayTable& rays,
                             const core::CameraCalibration& calib,
                             const Eigen::Isometry3d& world_from_depth, const cv::Mat& radiance_bgr,
                             int64_t frame) const {
  const int W = rays.width(), H = rays.height();
  cv::Mat z_m(H, W, CV_64F, cv::Scalar(0));
  const Eigen::Matrix3f R = world_from_depth.linear().cast<float>();
  const Eigen::Vector3f o = world_from_depth.translation().cast<float>();
  tbb::parallel_for(0, H, [&](int v) {
    std::vector<geometry::Ray> ray(static_cast<size_t>(W));
    std::vector<geometry::Hit> hit(static_cast<size_t>(W));
    for (int u = 0; u < W; ++u) ray[u] = geometry::Ray{o, R * rays.Direction(u, v), 0.0f, 1e30f};
    room.IntersectHere(ray.data(), hit.data(), ray.size());
    for (int u = 0; u < W; ++u) {
      if (hit[u].valid()) z_m.at<double>(v, u) = hit[u].t;  // directions have z = 1
    }
  });
  cv::Mat raw(H, W, CV_16UC1, cv::Scalar(0));
  tbb::parallel_for(0, H, [&](int v) {
    std::mt19937_64 rng = Stream(p_.seed, frame, 1000 + static_cast<uint64_t>(v));
    std::normal_distribution<double> N(0, 1);
    std::bernoulli_distribution half(0.5);
    for (int u = 0; u < W; ++u) {
      double z = z_m.at<double>(v, u);
      if (!(z > 0)) continue;
      if (p_.edge_hole_m > 0) {
        bool edge = false;
        for (int dv = -1; dv <= 1 && !edge; ++dv) {
          for (int du = -1; du <= 1 && !edge; ++du) {
            const int uu = std::clamp(u + du, 0, W - 1), vv = std::clamp(v + dv, 0, H - 1);
            const double zn = z_m.at<double>(vv, uu);
            edge = !(zn > 0) || std::abs(zn - z) > p_.edge_hole_m;
          }
        }
        if (edge) continue;
      }
      if (p_.dark_hole_level > 0 && !radiance_bgr.empty()) {
        const cv::Vec3f L = radiance_bgr.at<cv::Vec3f>(v, u);
        const double Y = 0.0722 * L[0] + 0.7152 * L[1] + 0.2126 * L[2];
        if (Y < p_.dark_hole_level && half(rng)) continue;
      }
      if (p_.depth_noise > 0) z += p_.depth_noise * z * z * N(rng);
      if (p_.depth_step > 0) {
        const double step = p_.depth_step * z * z;
        z = step * std::round(z / step);
      }
      const double r = std::round(z * calib.depth_scale);
      if (r > 0 && r < 65535) raw.at<uint16_t>(v, u) = static_cast<uint16_t>(r);
    }
  });
  return raw;
}

Eigen::Isometry3d CameraEffects::NextReportedPose(const Eigen::Isometry3d& world_from_camera) {
  std::normal_distribution<double> N(0, 1);
  const double deg = M_PI / 180;
  auto gauss3 = [&](double sigma) {
    return Eigen::Vector3d(sigma * N(pose_rng_), sigma * N(pose_rng_), sigma * N(pose_rng_));
  };
  drift_t_ += gauss3(p_.pose_drift_m);
  drift_r_ += gauss3(p_.pose_drift_deg * deg);
  const Eigen::Vector3d jt = gauss3(p_.pose_jitter_m), jr = gauss3(p_.pose_jitter_deg * deg);
  // The error in the world frame about the camera's centre, as a SLAM map's drift is.
  const Eigen::Isometry3d err = SmallMotion(drift_t_ + jt, drift_r_ + jr);
  Eigen::Isometry3d reported = world_from_camera;
  reported.linear() = err.linear() * world_from_camera.linear();
  reported.translation() = world_from_camera.translation() + err.translation();
  return reported;
}

}  // namespace relume::render
