#include "lib/io/color_linearizer.h"

#include <stdexcept>

namespace relume::io {

ColorLinearizer::ColorLinearizer(const core::CameraCalibration& calibration)
    : response_(calibration.response), exposure_(calibration.exposure) {
  if (!(exposure_ > 0)) throw std::invalid_argument("ColorLinearizer: exposure must be > 0");
  for (int c = 0; c < 256; ++c) {
    lut_[c] = static_cast<float>(response_.ToLinear(static_cast<uint8_t>(c)) / exposure_);
  }
}

void ColorLinearizer::LinearizeImage(const cv::Mat& bgr8, cv::Mat* linear,
                                     cv::Mat* saturated) const {
  if (bgr8.type() != CV_8UC3) throw std::invalid_argument("LinearizeImage: expected CV_8UC3");
  linear->create(bgr8.size(), CV_32FC3);
  if (saturated) saturated->create(bgr8.size(), CV_8UC1);
  for (int y = 0; y < bgr8.rows; ++y) {
    const auto* in = bgr8.ptr<cv::Vec3b>(y);
    auto* out = linear->ptr<cv::Vec3f>(y);
    uint8_t* sat = saturated ? saturated->ptr<uint8_t>(y) : nullptr;
    for (int x = 0; x < bgr8.cols; ++x) {
      out[x] = {lut_[in[x][0]], lut_[in[x][1]], lut_[in[x][2]]};
      if (sat) sat[x] = Saturated(in[x]) ? 255 : 0;
    }
  }
}

cv::Mat ColorLinearizer::Encode(const cv::Mat& linear) const {
  if (linear.type() != CV_32FC3) throw std::invalid_argument("Encode: expected CV_32FC3");
  cv::Mat out(linear.size(), CV_8UC3);
  for (int y = 0; y < linear.rows; ++y) {
    const auto* in = linear.ptr<cv::Vec3f>(y);
    auto* o = out.ptr<cv::Vec3b>(y);
    for (int x = 0; x < linear.cols; ++x) {
      for (int k = 0; k < 3; ++k) {
        o[x][k] = response_.ToCode(static_cast<float>(in[x][k] * exposure_));
      }
    }
  }
  return out;
}

}  // namespace relume::io
