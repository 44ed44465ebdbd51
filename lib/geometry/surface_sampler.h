#pragma once
// SampleSurface: ray-cast every used pixel of a frame onto the known mesh (method.md section 1)
// and attach its linear radiance. The mesh gives position and normal; the measured depth only
// vets the hit, rejecting pixels where the two disagree (an occluder missing from the mesh, or a
// pose error).

#include <cstdint>
#include <vector>

#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "lib/core/surface_sample_set.h"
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
  // Beyond this view angle (and up to grazing_limit_deg) a sample counts for less in learning:
  // weight cos(angle) / cos(grazing_weight_deg), the fall of the surface's projected area, since
  // a pixel seen at a grazing angle spans more surface and more of the colour-depth
  // misregistration. 90 = off (every sample weight 1, no weight array).
  double grazing_weight_deg = 90.0;
  // A pixel within depth_edge_px of a jump in the measured depth larger than depth_edge_rel of
  // its depth is rejected: with colour and depth from two sensors, registered to a pixel or two at
  // best, such a pixel's colour may belong to either side. Off (0) by default, chosen by
  // measurement: on the sim camera, whose depth is exact, 2 px took enough of the ceiling round
  // the lamp from the emitter fit to move the lamp's radiance from +11 % to +25 % of the truth.
  int depth_edge_px = 0;
  double depth_edge_rel = 0.1;
  // A saturated pixel within saturation_edge_px of a pixel darker than saturation_edge_dark of
  // the top code's radiance is rejected. A light source far brighter than the clip level
  // saturates every pixel whose footprint (lens blur, pixel filter) touches it, so the
  // saturated band round it lies on the dark surround: clipped to the top code, those pixels
  // read the surround several times too bright, and a model there, or an adaptive bandwidth
  // that learns from them, blurs the source into the room. Only a jump to far darker
  // neighbours marks a source's edge: a bright texture that saturates in places (a lit brick
  // wall) keeps its clipped samples. 0 = off. Chosen by measurement (bench/README.md): on the
  // sim scene's lamp 2 px and 0.15 lifted the estimate from 33.28 to 34.79 dB, and left room_c
  // (30.81 dB) and room_a unchanged; 1 px gave 0.1 dB less, and a brighter limit (0.3 to 0.7)
  // took saturated bricks of room_c's lit wall and cost it up to 0.3 dB.
  int saturation_edge_px = 2;
  double saturation_edge_dark = 0.15;
};

core::SurfaceSampleSet SampleSurface(const EmbreeScene& scene, const PixelRayTable& rays,
                                     const io::ColorLinearizer& linearizer,
                                     const Eigen::Isometry3d& world_from_camera,
                                     const cv::Mat& color_bgr8, const cv::Mat& depth_raw,
                                     double depth_scale, const SurfaceSamplerParams& params);
// The same, written over *out, whose arrays keep their storage: a caller that recycles its sets
// (graph::MessagePool) faults no pages in. Every field is written; a pixel the ray misses has NaN
// position, normal and radiance, whatever *out held.
void SampleSurface(const EmbreeScene& scene, const PixelRayTable& rays,
                   const io::ColorLinearizer& linearizer,
                   const Eigen::Isometry3d& world_from_camera, const cv::Mat& color_bgr8,
                   const cv::Mat& depth_raw, double depth_scale, const SurfaceSamplerParams& params,
                   core::SurfaceSampleSet* out);

// Ray-casts pixels from a pose: the rays SampleSurface and the ICP tracker both use.
void CastPixelRays(const EmbreeScene& scene, const PixelRayTable& rays,
                   const Eigen::Isometry3d& world_from_camera, const std::vector<uint32_t>& pixels,
                   std::vector<Ray>* ray_buffer, std::vector<Hit>* hits);

}  // namespace relume::geometry
