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
#include "lib/geometry/depth_registration.h"
#include "lib/geometry/embree_scene.h"
#include "lib/geometry/pixel_rays.h"
#include "lib/geometry/surface_sampler.h"
#include "lib/io/color_linearizer.h"

namespace relume::geometry {

class FrameSampler {
 public:
  FrameSampler(std::shared_ptr<const EmbreeScene> room, const SurfaceSamplerParams& params);

  // depth_raw is the camera's own: the depth camera's where the calibration has a depth_camera
  // (DepthRegistrar). Throws std::invalid_argument for images that do not match the calibration, or
  // a non-finite pose (SampleSurface). exposure_s: the exposure the camera reported for this frame
  // (0: none). A camera that reports it (a V4L2 webcam under auto exposure) has its frames'
  // radiance scaled to the exposure of the first frame that reported one, so that the learner's
  // gain fit is left only what the report does not cover (white balance); a non-finite or negative
  // report is refused (std::invalid_argument).
  core::SurfaceSampleSet Sample(const cv::Mat& color_bgr8, const cv::Mat& depth_raw,
                                const core::CameraCalibration& calibration,
                                const Eigen::Isometry3d& world_from_camera, double exposure_s = 0);
  // The same, written over *out, whose arrays keep their storage (SampleSurface).
  void Sample(const cv::Mat& color_bgr8, const cv::Mat& depth_raw,
              const core::CameraCalibration& calibration,
              const Eigen::Isometry3d& world_from_camera, double exposure_s,
              core::SurfaceSampleSet* out);
  // The exposure that radiance is scaled to; 0 until a frame reported one.
  double reference_exposure_s() const { return reference_exposure_s_; }

  const EmbreeScene& room() const { return *room_; }
  const SurfaceSamplerParams& params() const { return params_; }

 private:
  void UseCalibration(const core::CameraCalibration& calibration);

  std::shared_ptr<const EmbreeScene> room_;
  SurfaceSamplerParams params_;
  std::unique_ptr<core::CameraCalibration> calibration_;  // the one rays_ and lin_ were made for
  std::unique_ptr<PixelRayTable> rays_;
  std::unique_ptr<io::ColorLinearizer> lin_;
  DepthRegistrar registrar_;
  double reference_exposure_s_ = 0;
};

}  // namespace relume::geometry
