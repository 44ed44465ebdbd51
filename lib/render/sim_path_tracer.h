#pragma once
// The camera simulator's path tracer: renders what an RGB-D camera records of a SimScene, with
// emitters, textures and interreflection. Next-event estimation samples the emissive triangles
// (by area times luminance), which emit on the side their normal faces (quads: u x v; boxes:
// outwards); indirect bounces are cosine-sampled, and emission they meet is not
// counted again, so each light path is counted once. Colour leaves it as a camera writes it:
// linear radiance times exposure, through the response, clipped (windows and lamps saturate);
// depth along the optical axis as 16-bit raw at the calibration's scale.

#include <memory>
#include <vector>

#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "lib/core/camera_calibration.h"
#include "lib/geometry/embree_scene.h"
#include "lib/geometry/pixel_rays.h"
#include "lib/render/sim_scene.h"

namespace relume::render {

struct SimRenderParams {
  int spp = 8;
  int max_bounces = 3;
  // Past max_bounces a path goes on with the chance its throughput gives (Russian roulette), so
  // that the light is converged, not cut off: a truncated room would hold less indirect light
  // than its own surfaces show, and the emitter fit, like any inverse method, would read that as
  // darker walls and brighter lamps. Off: exactly max_bounces.
  bool russian_roulette = true;
  int max_path = 32;  // bounces, roulette or not
  uint64_t seed = 11;
};

struct SimFrame {
  cv::Mat color_bgr8;
  cv::Mat depth_raw;
  cv::Mat radiance_bgr;  // CV_32FC3, linear, before exposure and clipping
};

class SimPathTracer {
 public:
  explicit SimPathTracer(std::shared_ptr<const SimScene> scene);
  // shutter: world_from_camera at instants spread evenly over the exposure (empty: the camera
  // holds still at world_from_camera). A pixel's path samples are stratified over them in time,
  // so a camera that moves while the shutter is open records motion blur, as a real one does;
  // depth is taken at world_from_camera, the frame's instant.
  SimFrame Render(const geometry::PixelRayTable& rays, const core::CameraCalibration& calibration,
                  const Eigen::Isometry3d& world_from_camera, const SimRenderParams& params,
                  uint64_t frame, const std::vector<Eigen::Isometry3d>& shutter = {}) const;
  // Outgoing radiance estimate at a surface point (for tests): n paths.
  Eigen::Vector3f Radiance(const geometry::Ray& ray, const SimRenderParams& params, uint64_t frame,
                           uint64_t pixel, int sample) const;
  const geometry::EmbreeScene& embree() const { return *embree_; }

 private:
  std::shared_ptr<const SimScene> scene_;
  std::shared_ptr<geometry::EmbreeDevice> device_;
  std::unique_ptr<geometry::EmbreeScene> embree_;
  std::vector<uint32_t> emitters_;  // triangle ids
  std::vector<float> emitter_cdf_;
  float emitter_total_ = 0;
};

}  // namespace relume::render
