#include "lib/geometry/relocalizer.h"

#include <algorithm>
#include <cmath>

#include <tbb/parallel_for.h>

namespace relume::geometry {

Relocalizer::Relocalizer(const EmbreeScene& scene, const core::CameraIntrinsics& K,
                         RelocalizerParams params)
    : scene_(scene), params_(std::move(params)) {
  const Eigen::AlignedBox3f box = scene.Bounds();
  const Eigen::Vector3d up = params_.world_up.normalized();
  // Free-space positions: every axis ray hits the room, none nearer than the clearance.
  const double c = params_.min_clearance_m, h = params_.position_step_m;
  for (double x = box.min().x() + c; x <= box.max().x() - c; x += h) {
    for (double y = box.min().y() + c; y <= box.max().y() - c; y += h) {
      for (double z = box.min().z() + c; z <= box.max().z() - c; z += h) {
        const Eigen::Vector3f p(static_cast<float>(x), static_cast<float>(y),
                                static_cast<float>(z));
        bool inside = true;
        for (int a = 0; a < 6 && inside; ++a) {
          Eigen::Vector3f d = Eigen::Vector3f::Zero();
          d[a / 2] = a % 2 ? -1.0f : 1.0f;
          const Hit hit = scene.Intersect(Ray{p, d, 0.0f, 1e30f});
          inside = hit.valid() && hit.t > c;
        }
        if (inside) positions_.emplace_back(x, y, z);
      }
    }
  }
  // Viewing directions: yaw about up, pitch towards it; the camera's x axis stays level.
  Eigen::Vector3d ref =
      std::abs(up.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
  const Eigen::Vector3d e1 = (ref - ref.dot(up) * up).normalized(), e2 = up.cross(e1);
  for (int i = 0; i < params_.yaw_steps; ++i) {
    const double yaw = 2 * M_PI * i / params_.yaw_steps;
    for (double pd : params_.pitch_deg) {
      const double pitch = pd * M_PI / 180.0;
      const Eigen::Vector3d fwd =
          std::cos(pitch) * (std::cos(yaw) * e1 + std::sin(yaw) * e2) + std::sin(pitch) * up;
      const Eigen::Vector3d xc = fwd.cross(up).normalized();
      Eigen::Matrix3d R;
      R.col(0) = xc;
      R.col(1) = fwd.cross(xc);
      R.col(2) = fwd;
      rotations_.push_back(R);
    }
  }
  // Comparison pixels: block centres of a width x height tiling, through the real lens.
  const PixelRayTable table(K);
  for (int j = 0; j < params_.height; ++j) {
    for (int i = 0; i < params_.width; ++i) {
      const cv::Point2i lo(i * K.width / params_.width, j * K.height / params_.height);
      const cv::Point2i hi((i + 1) * K.width / params_.width, (j + 1) * K.height / params_.height);
      block_lo_.push_back(lo);
      block_hi_.push_back(hi);
      dirs_.push_back(table.Direction((lo.x + hi.x) / 2, (lo.y + hi.y) / 2));
    }
  }
}

std::vector<RelocalizationCandidate> Relocalizer::Search(const cv::Mat& depth_raw,
                                                         double depth_scale) const {
  CV_Assert(depth_raw.type() == CV_16UC1);
  // Measured depth per block: the mean of valid readings; NaN where fewer than half are valid.
  const size_t n = dirs_.size();
  std::vector<float> measured(n, NAN);
  for (size_t k = 0; k < n; ++k) {
    double sum = 0;
    int valid = 0, total = 0;
    for (int v = block_lo_[k].y; v < block_hi_[k].y; ++v) {
      for (int u = block_lo_[k].x; u < block_hi_[k].x; ++u) {
        ++total;
        const uint16_t d = depth_raw.at<uint16_t>(v, u);
        if (d == 0) continue;
        sum += d / depth_scale;
        ++valid;
      }
    }
    if (valid * 2 >= total && valid > 0) measured[k] = static_cast<float>(sum / valid);
  }
  const size_t poses = positions_.size() * rotations_.size();
  std::vector<RelocalizationCandidate> all(poses);
  tbb::parallel_for(size_t{0}, poses, [&](size_t q) {
    const Eigen::Vector3d& p = positions_[q / rotations_.size()];
    const Eigen::Matrix3d& R = rotations_[q % rotations_.size()];
    const Eigen::Matrix3f Rf = R.cast<float>();
    std::vector<Ray> rays(n);
    std::vector<Hit> hits(n);
    for (size_t k = 0; k < n; ++k) rays[k] = Ray{p.cast<float>(), Rf * dirs_[k], 0.0f, 1e30f};
    scene_.Intersect(rays.data(), hits.data(), n);
    double err = 0;
    int used = 0;
    for (size_t k = 0; k < n; ++k) {
      if (!std::isfinite(measured[k])) continue;
      ++used;
      const double d = hits[k].valid() ? hits[k].t : 1e9;  // t is depth: directions have z = 1
      err += std::min(params_.truncation_m, std::abs(d - measured[k]));
    }
    all[q].world_from_camera.linear() = R;
    all[q].world_from_camera.translation() = p;
    all[q].score = used ? err / used : 1e9;
  });
  const size_t keep = std::min<size_t>(all.size(), static_cast<size_t>(std::max(1, params_.keep)));
  std::partial_sort(all.begin(), all.begin() + keep, all.end(),
                    [](const auto& a, const auto& b) { return a.score < b.score; });
  all.resize(keep);
  return all;
}

RelocalizationOutcome Relocalize(const Relocalizer& relocalizer, const EmbreeScene& scene,
                                 const PixelRayTable& rays, const cv::Mat& depth_raw,
                                 double depth_scale, const IcpParams& icp, IcpResult* result) {
  std::vector<IcpResult> ok;
  for (const auto& c : relocalizer.Search(depth_raw, depth_scale)) {
    IcpResult r = AlignDepthToMesh(scene, rays, depth_raw, depth_scale, c.world_from_camera, icp);
    if (r.ok && !r.degenerate) ok.push_back(r);
  }
  if (ok.empty()) return RelocalizationOutcome::kNoFit;
  std::sort(ok.begin(), ok.end(), [](const IcpResult& a, const IcpResult& b) {
    return a.inlier_ratio > b.inlier_ratio ||
           (a.inlier_ratio == b.inlier_ratio && a.rms_m < b.rms_m);
  });
  for (size_t k = 1; k < ok.size(); ++k) {
    const Eigen::Isometry3d d = ok[0].world_from_camera.inverse() * ok[k].world_from_camera;
    const bool distinct = d.translation().norm() > 0.3 ||
                          Eigen::AngleAxisd(d.rotation()).angle() > 20.0 * M_PI / 180.0;
    if (distinct && ok[k].inlier_ratio > ok[0].inlier_ratio - 0.03) {
      return RelocalizationOutcome::kAmbiguous;
    }
  }
  *result = ok[0];
  return RelocalizationOutcome::kFound;
}

}  // namespace relume::geometry
