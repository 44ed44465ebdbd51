#pragma once
// CameraCalibration: everything needed to turn an RgbdFrame's codes into rays and radiance.

#include <optional>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "lib/core/camera_response.h"

namespace relume::core {

// Pinhole intrinsics with OpenCV's distortion model. Pixel centres sit at integer coordinates:
// pixel (u, v) covers [u - 0.5, u + 0.5).
struct CameraIntrinsics {
  int width = 0;
  int height = 0;
  double fx = 0, fy = 0, cx = 0, cy = 0;
  // k1 k2 p1 p2 [k3 [k4 k5 k6]]; empty or all zero means no distortion.
  std::vector<double> distortion;
};

// The focal length a pixel's footprint is measured with: a pixel at depth d spans about
// d / MeanFocalPx metres. The one definition, so that every user sizes pixels alike.
inline double MeanFocalPx(const CameraIntrinsics& k) {
  return 0.5 * (k.fx + k.fy);
}

// A depth camera beside the colour camera. Its images have the colour camera's size.
struct DepthCamera {
  CameraIntrinsics intrinsics;
  Eigen::Isometry3d color_from_depth = Eigen::Isometry3d::Identity();  // metres
};

struct CameraCalibration {
  std::string source;  // file it came from, for messages
  CameraIntrinsics intrinsics;
  double depth_scale = 5000.0;  // raw depth units per metre
  CameraResponse response = CameraResponse::Srgb();
  double exposure = 1.0;  // linear = response^-1(code) / exposure
  // The camera holds its exposure and white balance (set by hand, or stamped per frame), so a
  // learner takes the codes at face value instead of fitting a gain per frame.
  bool exposure_fixed = false;
  // Present when depth is not registered to colour: depth maps are the depth camera's own, and
  // every user of depth takes them through geometry::DepthRegistrar.
  std::optional<DepthCamera> depth_camera;
  // Where the colour camera sits in the frame a log's poses describe (a depth camera, a tracked
  // body): world_from_color = world_from_tracked * tracked_from_color. Identity: the poses are
  // the colour camera's.
  Eigen::Isometry3d tracked_from_color = Eigen::Isometry3d::Identity();  // metres
};

// The colour camera's pose from a logged one: the one place the rig offset is applied.
inline Eigen::Isometry3d ColorPoseFromTracked(const CameraCalibration& c,
                                              const Eigen::Isometry3d& world_from_tracked) {
  return world_from_tracked * c.tracked_from_color;
}

}  // namespace relume::core
