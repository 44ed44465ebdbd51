#pragma once
// Depth registration: a depth camera's map as the colour camera would have measured it, for a
// calibration whose depth is not registered to colour (CameraCalibration::depth_camera). Every
// user of depth (the ray-caster's check, the tracker's ICP, fusion) works in the colour
// camera's image, so each takes its depth through a DepthRegistrar.
//
// Each depth pixel's footprint (its four corners, each at the mean depth of the readings around
// it on the same surface) is carried into the colour camera and fills the colour pixels whose
// centres it covers, the nearest surface winning, so the result has no resampling holes at any
// magnification between the two cameras, however a surface is slanted. The value
// written is the depth of the footprint's centre along the colour camera's optical axis. A
// colour pixel no footprint covers (occluded from the depth camera, or outside its view) reads
// 0, no reading.
//
// OpenCV's cv::rgbd::registerDepth does the same with one point per depth pixel; on a 640x480
// map it left every other colour pixel empty under a 2.5 px shift (it rounds half to even) and
// took 20 ms, so it is not used.

#include <atomic>
#include <cstdint>
#include <memory>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "lib/core/camera_calibration.h"
#include "lib/geometry/pixel_rays.h"

namespace relume::geometry {

class DepthRegistrar {
 public:
  // The depth map in the colour camera's image: depth_raw itself when the calibration has no
  // depth_camera (it is registered already), else its registration, held here until the next
  // call. Throws std::invalid_argument for a map that is not CV_16UC1 of the calibration's size,
  // and for a colour camera with the tilted-sensor distortion model (14 coefficients). An empty
  // map (a frame without depth) is returned as it is.
  const cv::Mat& InColor(const cv::Mat& depth_raw, const core::CameraCalibration& calibration);

 private:
  void UseCalibration(const core::CameraCalibration& calibration);

  std::unique_ptr<core::CameraCalibration> calibration_;  // the one the tables were made for
  std::unique_ptr<PixelRayTable> centres_;                // the depth camera's pixel centres
  std::unique_ptr<PixelRayTable> corners_;  // its pixel corners: (u - 0.5, v - 0.5) at (u, v)
  std::vector<Eigen::Vector2f> corner_px_;  // shared corners' colour pixel coordinates, or NaN
  std::unique_ptr<std::atomic<uint32_t>[]> z_buffer_;  // nearest raw depth per colour pixel
  cv::Mat registered_;
};

// Projects a point in the colour camera's frame (z > 0) to pixel coordinates with OpenCV's
// distortion model (up to 12 coefficients: radial, tangential, rational and thin prism).
Eigen::Vector2d ProjectToPixel(const core::CameraIntrinsics& k, const Eigen::Vector3d& p_camera);

}  // namespace relume::geometry
