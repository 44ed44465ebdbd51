#include "lib/geometry/pixel_rays.h"

#include <opencv2/calib3d.hpp>

namespace relume::geometry {

PixelRayTable::PixelRayTable(const core::CameraIntrinsics& K)
    : intrinsics_(K), width_(K.width), height_(K.height) {
  dirs_.resize(static_cast<size_t>(width_) * height_);
  bool distorted = false;
  for (double d : K.distortion) distorted |= d != 0;
  if (!distorted) {
    for (int v = 0; v < height_; ++v) {
      for (int u = 0; u < width_; ++u) {
        dirs_[v * width_ + u] = Eigen::Vector3f(static_cast<float>((u - K.cx) / K.fx),
                                                static_cast<float>((v - K.cy) / K.fy), 1.0f);
      }
    }
    return;
  }
  std::vector<cv::Point2d> pixels;
  pixels.reserve(dirs_.size());
  for (int v = 0; v < height_; ++v) {
    for (int u = 0; u < width_; ++u) pixels.emplace_back(u, v);
  }
  cv::Mat cam = (cv::Mat_<double>(3, 3) << K.fx, 0, K.cx, 0, K.fy, K.cy, 0, 0, 1);
  std::vector<cv::Point2d> normalized;
  // OpenCV's default five fixed-point iterations leave ~0.1 px error at strong distortion;
  // iterate to convergence instead.
  cv::undistortPoints(
      pixels, normalized, cam, K.distortion, cv::noArray(), cv::noArray(),
      cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 100, 1e-12));
  for (size_t i = 0; i < normalized.size(); ++i) {
    dirs_[i] = Eigen::Vector3f(static_cast<float>(normalized[i].x),
                               static_cast<float>(normalized[i].y), 1.0f);
  }
}

}  // namespace relume::geometry
