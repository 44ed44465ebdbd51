#include "lib/geometry/motion_blur.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "lib/core/param_error.h"
#include "lib/core/sample_flags.h"

namespace relume::geometry {

void Validate(const MotionBlurParams& p) {
  if (!(p.shutter_s >= 0 && std::isfinite(p.shutter_s))) {
    throw core::ParamError("shutter_s", "must be >= 0 (0 = off)");
  }
  if (!(p.half_weight_px > 0 && std::isfinite(p.half_weight_px))) {
    throw core::ParamError("blur_half_weight_px", "must be > 0");
  }
  if (!(p.min_weight > 0 && p.min_weight <= 1)) {
    throw core::ParamError("blur_min_weight", "must be in (0, 1]");
  }
  if (!(p.max_gap_s > 0 && std::isfinite(p.max_gap_s))) {
    throw core::ParamError("max_gap_s", "must be > 0");
  }
}

namespace {

// The blur of a point at x_camera (this camera's frame), the last camera being prev_from_camera
// away, with scale = shutter_s / dt_s.
double BlurPx(const Eigen::Vector3d& b, const Eigen::Isometry3d& prev_from_camera,
              const core::CameraIntrinsics& k, double scale) {
  const Eigen::Vector3d a = prev_from_camera * b;
  if (!(a.z() > 0 && b.z() > 0)) return std::numeric_limits<double>::infinity();
  const double ia = 1 / a.z(), ib = 1 / b.z();
  const double du = k.fx * (a.x() * ia - b.x() * ib), dv = k.fy * (a.y() * ia - b.y() * ib);
  return std::sqrt(du * du + dv * dv) * scale;
}

}  // namespace

double MotionBlurPx(const Eigen::Vector3d& x_world, const Eigen::Isometry3d& world_from_camera_prev,
                    const Eigen::Isometry3d& world_from_camera, const core::CameraIntrinsics& k,
                    double dt_s, double shutter_s) {
  return BlurPx(world_from_camera.inverse() * x_world,
                world_from_camera_prev.inverse() * world_from_camera, k, shutter_s / dt_s);
}

MotionBlurWeigher::MotionBlurWeigher(const MotionBlurParams& p) : p_(p) {
  Validate(p_);
}

double MotionBlurWeigher::Weigh(const Eigen::Isometry3d& world_from_camera, int64_t stamp_ns,
                                const core::CameraIntrinsics& k, double exposure_s,
                                core::SurfaceSampleSet* set) {
  const std::optional<Eigen::Isometry3d> prev = last_pose_;
  const int64_t prev_stamp_ns = last_stamp_ns_;
  if (world_from_camera.matrix().allFinite()) {
    last_pose_ = world_from_camera;
    last_stamp_ns_ = stamp_ns;
  }
  if (p_.shutter_s == 0 || !prev || !world_from_camera.matrix().allFinite()) return 0;
  const double shutter_s = exposure_s > 0 && std::isfinite(exposure_s) ? exposure_s : p_.shutter_s;
  const double dt_s = static_cast<double>(stamp_ns - prev_stamp_ns) * 1e-9;
  if (!(dt_s > 0) || dt_s > p_.max_gap_s) return 0;
  if (set->weight.empty()) set->weight.assign(set->size(), 1.0f);
  // The camera's motion as one transform: a point's place in the last camera, from this one.
  const Eigen::Isometry3d prev_from_camera = prev->inverse() * world_from_camera;
  const Eigen::Isometry3d camera_from_world = world_from_camera.inverse();
  const double scale = shutter_s / dt_s, inv_half2 = 1 / (p_.half_weight_px * p_.half_weight_px);
  // Every 16th sample's blur, for the median; NaN where it was rejected.
  std::vector<float> blur((set->size() + 15) / 16, std::numeric_limits<float>::quiet_NaN());
  tbb::parallel_for(tbb::blocked_range<size_t>(0, set->size(), 4096), [&](const auto& r) {
    for (size_t i = r.begin(); i != r.end(); ++i) {
      if (set->flags[i] & core::kSampleRejectMask) continue;
      const double px = BlurPx(camera_from_world * set->position_world[i].cast<double>(),
                               prev_from_camera, k, scale);
      // Not finite (a point behind the last camera): as blurred as can be, but still learned.
      const double w = std::isfinite(px) ? 1 / (1 + px * px * inv_half2) : 0.0;
      set->weight[i] = static_cast<float>(set->weight[i] * std::max(p_.min_weight, w));
      if ((i & 15) == 0) blur[i / 16] = static_cast<float>(std::min(px, 1e6));
    }
  });
  blur.erase(std::remove_if(blur.begin(), blur.end(), [](float b) { return std::isnan(b); }),
             blur.end());
  if (blur.empty()) return 0;
  std::nth_element(blur.begin(), blur.begin() + blur.size() / 2, blur.end());
  return blur[blur.size() / 2];
}

}  // namespace relume::geometry
