#pragma once
// PixelRayTable: for each pixel centre (u, v) (integer coordinates, OpenCV convention), the
// undistorted camera-frame direction (x, y, 1). With z = 1, the ray parameter t of a hit is its
// depth along the optical axis, which is what a depth camera measures.

#include <vector>

#include <Eigen/Core>

#include "lib/core/camera_calibration.h"

namespace relume::geometry {

class PixelRayTable {
 public:
  explicit PixelRayTable(const core::CameraIntrinsics& intrinsics);
  int width() const { return width_; }
  int height() const { return height_; }
  const Eigen::Vector3f& Direction(int u, int v) const { return dirs_[v * width_ + u]; }
  const Eigen::Vector3f& Direction(size_t pixel_index) const { return dirs_[pixel_index]; }
  const core::CameraIntrinsics& intrinsics() const { return intrinsics_; }

 private:
  core::CameraIntrinsics intrinsics_;
  int width_, height_;
  std::vector<Eigen::Vector3f> dirs_;
};

}  // namespace relume::geometry
