#pragma once
// CameraCalibration: everything needed to turn an RgbdFrame's codes into rays and radiance.

#include <optional>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "lib/io/camera_response.h"

namespace relume::io {

// Pinhole intrinsics with OpenCV's distortion model. Pixel centres sit at integer coordinates:
// pixel (u, v) covers [u - 0.5, u + 0.5).
struct CameraIntrinsics {
  int width = 0;
  int height = 0;
  double fx = 0, fy = 0, cx = 0, cy = 0;
  // k1 k2 p1 p2 [k3 [k4 k5 k6]]; empty or all zero means no distortion.
  std::vector<double> distortion;
};

struct CameraCalibration {
  std::string source;  // file it came from, for messages
  CameraIntrinsics intrinsics;
  double depth_scale = 5000.0;  // raw depth units per metre
  CameraResponse response = CameraResponse::Srgb();
  double exposure = 1.0;  // linear = response^-1(code) / exposure
  // Present when depth is not registered to colour.
  std::optional<Eigen::Isometry3d> color_from_depth;
};

}  // namespace relume::io
