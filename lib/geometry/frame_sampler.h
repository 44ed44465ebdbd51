#pragma once
// FrameSampler: the ray-caster's whole job on one frame, the same for the raycaster node and for
// every offline user (benchmarks, evaluation): SampleSurface against one room with one set of
// parameters, with the pixel rays and the colour linearisation of the frame's calibration built
// once and rebuilt only when a frame brings a different calibration.

#include <memory>

#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "lib/core/camera_calibration.h"
#include "lib/core/surface_sample_set.h"
#include "lib/geometry/embree_scene.h"
#include "lib/geometry/pixel_rays.h"
#include "lib/geometry/surface_sampler.h"
#include "lib/io/color_linearizer.h"

namespace relume::geometry {

class FrameSampler {
 public:
  FrameSampler(std::shared_ptr<const EmbreeScene> room, const SurfaceSamplerParams& params);

  // Throws std::invalid_argument for images that do not match the calibration, or a non-finite
  // pose (SampleSurface).
  core::SurfaceSampleSet Sample(const cv::Mat& color_bgr8, const cv::Mat& depth_raw,
                                const core::CameraCalibration& calibration,
                                const Eigen::Isometry3d& world_from_camera);

  const EmbreeScene& room() const { return *room_; }
  const SurfaceSamplerParams& params() const { return params_; }

 private:
  void UseCalibration(const core::CameraCalibration& calibration);

  std::shared_ptr<const EmbreeScene> room_;
  SurfaceSamplerParams params_;
  std::unique_ptr<core::CameraCalibration> calibration_;  // the one rays_ and lin_ were made for
  std::unique_ptr<PixelRayTable> rays_;
  std::unique_ptr<io::ColorLinearizer> lin_;
};

}  // namespace relume::geometry
