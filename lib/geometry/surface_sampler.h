#pragma once
// SampleSurface: ray-cast every used pixel of a frame onto the known mesh (method.md section 1)
// and attach its linear radiance. The mesh gives position and normal; the measured depth only
// vets the hit, rejecting pixels where the two disagree (an occluder missing from the mesh, or a
// pose error).

#include <cstdint>
#include <vector>

#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "lib/geometry/embree_scene.h"
#include "lib/geometry/pixel_rays.h"
#include "lib/io/color_linearizer.h"

namespace relume::geometry {

struct SurfaceSamplerParams {
  int pixel_stride = 1;
  cv::Rect roi;  // empty = the whole image
  bool check_depth = true;
  // A hit is rejected when |measured - cast| > depth_tolerance_m + depth_tolerance_rel * depth.
  double depth_tolerance_m = 0.02;
  double depth_tolerance_rel = 0.02;
  double grazing_limit_deg = 80.0;  // angle between the view ray and the surface normal
};

struct SampleCounts {
  uint32_t pixels = 0;     // pixels considered (ROI at stride)
  uint32_t used = 0;       // no rejection flag
  uint32_t saturated = 0;  // used, but a channel saturated (flag only)
  uint32_t no_hit = 0;
  uint32_t depth_mismatch = 0;
  uint32_t grazing = 0;
  uint32_t invalid = 0;   // non-finite radiance or geometry
  uint32_t no_depth = 0;  // used without a depth check: the sensor had no reading
};

// Structure of arrays, one entry per considered pixel; flags are msgs::SampleFlags bits.
struct SurfaceSampleSet {
  std::vector<Eigen::Vector3f> position_world;
  std::vector<Eigen::Vector3f> normal_world;
  std::vector<Eigen::Vector3f> radiance_linear;
  std::vector<uint32_t> pixel_index;
  std::vector<uint8_t> flags;
  SampleCounts counts;
  size_t size() const { return pixel_index.size(); }
};

SurfaceSampleSet SampleSurface(const EmbreeScene& scene, const PixelRayTable& rays,
                               const io::ColorLinearizer& linearizer,
                               const Eigen::Isometry3d& world_from_camera,
                               const cv::Mat& color_bgr8, const cv::Mat& depth_raw,
                               double depth_scale, const SurfaceSamplerParams& params);

// Ray-casts pixels from a pose: the rays SampleSurface and the ICP tracker both use.
void CastPixelRays(const EmbreeScene& scene, const PixelRayTable& rays,
                   const Eigen::Isometry3d& world_from_camera, const std::vector<uint32_t>& pixels,
                   std::vector<Ray>* ray_buffer, std::vector<Hit>* hits);

}  // namespace relume::geometry
