#include "lib/render/compositor.h"

#include <algorithm>

namespace relume::render {

cv::Mat CompositeLinear(const cv::Mat& background, const cv::Mat& added, const cv::Mat& M) {
  CV_Assert(background.type() == CV_32FC3 && added.type() == CV_32FC3 && M.type() == CV_32FC1);
  CV_Assert(background.size() == added.size() && background.size() == M.size());
  cv::Mat out(background.size(), CV_32FC3);
  for (int v = 0; v < out.rows; ++v) {
    for (int u = 0; u < out.cols; ++u) {
      const float m = M.at<float>(v, u);
      const cv::Vec3f& b = background.at<cv::Vec3f>(v, u);
      const cv::Vec3f& s = added.at<cv::Vec3f>(v, u);
      cv::Vec3f& f = out.at<cv::Vec3f>(v, u);
      for (int k = 0; k < 3; ++k) f[k] = std::max(0.0f, s[k] + (1.0f - m) * b[k]);
    }
  }
  return out;
}

cv::Mat CompositeBgr8(const cv::Mat& background_bgr8, const cv::Mat& added, const cv::Mat& M,
                      const cv::Mat& a, const io::ColorLinearizer& linearizer,
                      const Eigen::Vector3f& gain_rgb) {
  const float gain_bgr[3] = {gain_rgb.z(), gain_rgb.y(), gain_rgb.x()};
  CV_Assert(background_bgr8.type() == CV_8UC3 && added.size() == background_bgr8.size());
  cv::Mat out = background_bgr8.clone();
  for (int v = 0; v < out.rows; ++v) {
    for (int u = 0; u < out.cols; ++u) {
      const float m = M.at<float>(v, u);
      if (m == 0 && a.at<float>(v, u) == 0) continue;
      const cv::Vec3b& b8 = background_bgr8.at<cv::Vec3b>(v, u);
      const cv::Vec3f& s = added.at<cv::Vec3f>(v, u);
      cv::Vec3b& o = out.at<cv::Vec3b>(v, u);
      for (int k = 0; k < 3; ++k) {
        o[k] = linearizer.Code(
            std::max(0.0f, gain_bgr[k] * s[k] + (1.0f - m) * linearizer.Linear(b8[k])));
      }
    }
  }
  return out;
}

}  // namespace relume::render
