#pragma once
// ColorLinearizer: the one place where camera codes become linear radiance,
//   L = response^-1(code / 255) / exposure,
// as a 256-entry table per stream. A code of 255 is saturated: its true radiance is unknown and
// larger, so it is flagged, never extrapolated.

#include <array>
#include <cstdint>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "lib/core/camera_calibration.h"

namespace relume::io {

class ColorLinearizer {
 public:
  explicit ColorLinearizer(const core::CameraCalibration& calibration);

  static constexpr uint8_t kSaturatedCode = 255;
  float Linear(uint8_t code) const { return lut_[code]; }
  // BGR codes (OpenCV order) to linear RGB.
  Eigen::Vector3f LinearRgb(const cv::Vec3b& bgr) const {
    return {lut_[bgr[2]], lut_[bgr[1]], lut_[bgr[0]]};
  }
  static bool Saturated(const cv::Vec3b& bgr) {
    return bgr[0] == kSaturatedCode || bgr[1] == kSaturatedCode || bgr[2] == kSaturatedCode;
  }

  // Whole image: CV_32FC3 linear BGR, and a CV_8UC1 mask that is 255 where any channel saturates.
  void LinearizeImage(const cv::Mat& bgr8, cv::Mat* linear_bgr32f, cv::Mat* saturated_mask) const;
  // Inverse for display: linear BGR (CV_32FC3) to camera codes (CV_8UC3), clamped.
  cv::Mat Encode(const cv::Mat& linear_bgr32f) const;
  // One linear value to its camera code.
  uint8_t Code(float linear) const {
    return response_.ToCode(static_cast<float>(linear * exposure_));
  }

 private:
  core::CameraResponse response_;
  double exposure_;
  std::array<float, 256> lut_;
};

}  // namespace relume::io
