#pragma once
// The differential path tracer of method.md section 4 (Debevec 1998; Kan & Kaufmann 2013).
//
// For each primary ray through a pixel:
//   - it hits a virtual object: the path is traced in the room with the objects (I_{R+V}), with
//     the objects' materials, until it reaches the distant region Omega_D, where it stops and
//     takes the learned radiance;
//   - it hits a real surface inside the local region Omega_L: the paths of I_R and I_{R+V} are
//     the same, with the same random numbers, until one of them meets a virtual object. Only
//     from there on do they differ, so only there is the room traced twice. A path that never
//     meets an object adds nothing, and costs no radiance query at all;
//   - anything else: I_R = I_{R+V}, nothing to trace.
// Local real surfaces are Lambertian with one reflectance rho; seen through a specular bounce
// they read the learned field instead (no diffuse noise inside a reflection). A distant point
// with no estimate is taken as Lambertian rho and the path goes on, rather than reading black.
// Pixels whose rays cannot reach the projection of Omega_L are not traced at all.
//
// Output (all linear, camera units): the image the objects add,
//   added = M * I_{R+V} + (1 - M) * a * (I_{R+V} - I_R),
// so that the composite is I_F = added + (1 - M) * I_B; plus M, a, and the denoiser's guides.

#include <cstdint>

#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "lib/geometry/pixel_rays.h"
#include "lib/render/ar_scene.h"
#include "lib/render/distant_radiance.h"
#include "lib/render/emitter_sampler.h"

namespace relume::render {

struct RenderParams {
  int spp = 2;
  int max_depth = 4;                                      // bounces after the primary hit
  Eigen::Vector3f rho = Eigen::Vector3f::Constant(0.5f);  // local real surfaces, linear RGB
  uint64_t seed = 1;
  uint64_t frame = 0;  // a new frame draws new numbers
  bool jitter = true;  // sub-pixel jitter of primary rays; off: through the pixel centre
};

struct RenderStats {
  uint64_t pixels = 0;           // in the image
  uint64_t pixels_traced = 0;    // whose rays can reach Omega_L
  uint64_t paths = 0;            // primary rays cast
  uint64_t rays = 0;             // every ray cast, primary and shadow rays included
  uint64_t shadow_rays = 0;      // towards emitters (next-event estimation)
  uint64_t specular_events = 0;  // bounces that took a mirror or GGX branch
  uint64_t divergent_paths = 0;  // local paths that met an object (traced in both rooms)
  uint64_t distant_queries = 0, missing_queries = 0, escaped = 0;
  double ms = 0;
};

struct DifferentialImage {
  cv::Mat added;  // CV_32FC3, linear BGR
  cv::Mat M, a;   // CV_32FC1: fractions of primary rays hitting an object, hitting Omega_L
  // Guides, from the ray through each traced pixel's centre (room with objects).
  cv::Mat normal_world;    // CV_32FC3 (x, y, z); zero where not traced or no hit
  cv::Mat position_world;  // CV_32FC3
  cv::Mat depth_m;         // CV_32FC1, along the optical axis; 0 where none
  cv::Mat object_id;       // CV_32SC1: -2 not traced / no hit, -1 room, k object k
  // CV_32FC1: the variance of each traced pixel's added luminance (of the mean over its samples),
  // from the samples' spread; -1 where it cannot be told (one sample, or nothing traced).
  cv::Mat variance;
  RenderStats stats;
};

// emitters, when given and not empty, are sampled at every non-specular vertex (next-event
// estimation, weighted against the BSDF sample by the power heuristic), and paths that meet one
// take its radiance rather than the field's; local real surfaces take its reflectance per
// triangle. Null or empty: no light sample, no extra ray.
DifferentialImage RenderDifferential(const ArScene& scene, const DistantRadiance& distant,
                                     const geometry::PixelRayTable& rays,
                                     const Eigen::Isometry3d& world_from_camera,
                                     const RenderParams& params,
                                     const EmitterSampler* emitters = nullptr);

// Which pixels can see Omega_L: CV_8UC1, 255 where a ray through any point of the pixel may enter
// the local box. Exact for the pinhole model after undistortion (a box projects to the convex
// hull of its corners), widened by a pixel for the jitter.
cv::Mat LocalCoverage(const ArScene& scene, const geometry::PixelRayTable& rays,
                      const Eigen::Isometry3d& world_from_camera);

}  // namespace relume::render
