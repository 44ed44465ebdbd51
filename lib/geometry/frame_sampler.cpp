#include "lib/geometry/frame_sampler.h"

#include <cmath>
#include <stdexcept>
#include <string>

namespace relume::geometry {
namespace {

bool SameCalibration(const core::CameraCalibration& a, const core::CameraCalibration& b) {
  const core::CameraIntrinsics &p = a.intrinsics, &q = b.intrinsics;
  return p.width == q.width && p.height == q.height && p.fx == q.fx && p.fy == q.fy &&
         p.cx == q.cx && p.cy == q.cy && p.distortion == q.distortion && a.exposure == b.exposure &&
         a.response.table() == b.response.table();
}

}  // namespace

FrameSampler::FrameSampler(std::shared_ptr<const EmbreeScene> room,
                           const SurfaceSamplerParams& params)
    : room_(std::move(room)), params_(params) {
  if (!room_) throw std::invalid_argument("FrameSampler: no room scene");
}

void FrameSampler::UseCalibration(const core::CameraCalibration& calibration) {
  if (calibration_ && SameCalibration(*calibration_, calibration)) return;
  calibration_ = std::make_unique<core::CameraCalibration>(calibration);
  rays_ = std::make_unique<PixelRayTable>(calibration.intrinsics);
  lin_ = std::make_unique<io::ColorLinearizer>(calibration);
}

core::SurfaceSampleSet FrameSampler::Sample(const cv::Mat& color_bgr8, const cv::Mat& depth_raw,
                                            const core::CameraCalibration& calibration,
                                            const Eigen::Isometry3d& world_from_camera,
                                            double exposure_s) {
  core::SurfaceSampleSet set;
  Sample(color_bgr8, depth_raw, calibration, world_from_camera, exposure_s, &set);
  return set;
}

void FrameSampler::Sample(const cv::Mat& color_bgr8, const cv::Mat& depth_raw,
                          const core::CameraCalibration& calibration,
                          const Eigen::Isometry3d& world_from_camera, double exposure_s,
                          core::SurfaceSampleSet* out) {
  if (!std::isfinite(exposure_s) || exposure_s < 0) {
    throw std::invalid_argument("FrameSampler: the frame's exposure_s is " +
                                std::to_string(exposure_s) + " (0 = not reported)");
  }
  UseCalibration(calibration);
  core::SurfaceSampleSet& set = *out;
  SampleSurface(*room_, *rays_, *lin_, world_from_camera, color_bgr8,
                registrar_.InColor(depth_raw, calibration), calibration.depth_scale, params_, &set);
  set.exposure_fixed = calibration.exposure_fixed;
  if (exposure_s > 0) {
    if (reference_exposure_s_ == 0) reference_exposure_s_ = exposure_s;
    const float scale = static_cast<float>(reference_exposure_s_ / exposure_s);
    set.exposure_relative = exposure_s / reference_exposure_s_;
    if (scale != 1.0f) {
      for (Eigen::Vector3f& L : set.radiance_linear) L *= scale;
      set.saturation_linear *= scale;
    }
  }
}

}  // namespace relume::geometry
