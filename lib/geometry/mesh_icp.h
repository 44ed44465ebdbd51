#pragma once
// Frame-to-mesh point-to-plane ICP with projective data association, as in KinectFusion, except
// that the model is the known mesh and association is an Embree ray-cast: the measured point of
// pixel u pairs with the mesh point that the ray through u hits under the current pose estimate.
// Coarse to fine over pixel strides, Gauss-Newton on a twist in the world frame with Huber
// weights and a distance gate that tightens per level.

#include <vector>

#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "lib/geometry/embree_scene.h"
#include "lib/geometry/pixel_rays.h"

namespace relume::geometry {

struct IcpLevel {
  int pixel_stride;
  int iterations;
  double max_distance_m;  // pairs farther apart than this are outliers at this level
};

struct IcpParams {
  std::vector<IcpLevel> levels = {
      {32, 15, 1.0}, {16, 12, 0.3}, {8, 10, 0.1}, {4, 8, 0.04}, {2, 5, 0.02}};
  double huber_m = 0.01;
  double min_depth_m = 0.1;
  double max_depth_m = 10.0;
  double stop_twist = 1e-6;  // |dxi| below which a level has converged
  // Loss test on the final level: too few inliers or too large a residual.
  double min_inlier_ratio = 0.5;
  double max_rms_m = 0.015;
  // Loss test: a view whose geometry leaves a direction unconstrained (a bare wall, a floor and a
  // wall) cannot fix the pose along it, which then stays where the starting guess put it. Above
  // 0, such frames are reported lost instead. Off by default: a hand-held scan meets such views
  // often, and keeping them tracks through them (bench/README.md).
  double min_conditioning = 0.0;
};

struct IcpResult {
  Eigen::Isometry3d world_from_camera = Eigen::Isometry3d::Identity();
  double rms_m = 0;         // inlier point-to-plane RMS at the finest level
  double inlier_ratio = 0;  // inliers / pixels with valid depth, finest level
  int inliers = 0;
  int iterations = 0;
  double conditioning = 0;  // smallest / largest eigenvalue of the scaled normal matrix
  bool degenerate = false;  // conditioning < min_conditioning
  bool ok = false;          // passed the loss test
};

IcpResult AlignDepthToMesh(const EmbreeScene& scene, const PixelRayTable& rays,
                           const cv::Mat& depth_raw, double depth_scale,
                           const Eigen::Isometry3d& initial_world_from_camera,
                           const IcpParams& params);

}  // namespace relume::geometry
