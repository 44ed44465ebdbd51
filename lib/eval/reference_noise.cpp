#include "lib/eval/reference_noise.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <vector>

namespace relume::eval {
namespace {

constexpr size_t kMinPixels = 100;

bool Usable(const cv::Vec3f& v) {
  return std::isfinite(v[0]) && std::isfinite(v[1]) && std::isfinite(v[2]) &&
         std::max({v[0], v[1], v[2]}) < 1.0f;
}

}  // namespace

double ReferenceNoiseSigma(const cv::Mat& image) {
  if (image.type() != CV_32FC3) {
    throw std::invalid_argument("ReferenceNoiseSigma: the image must be CV_32FC3");
  }
  const int w = image.cols, h = image.rows;
  if (w < 3 || h < 3) return NAN;
  std::vector<uint8_t> usable(static_cast<size_t>(w) * h);
  for (int y = 0; y < h; ++y) {
    const cv::Vec3f* row = image.ptr<cv::Vec3f>(y);
    for (int x = 0; x < w; ++x) usable[static_cast<size_t>(y) * w + x] = Usable(row[x]);
  }
  double sum_abs[3] = {0, 0, 0};
  size_t n = 0;
  for (int y = 1; y + 1 < h; ++y) {
    const cv::Vec3f* up = image.ptr<cv::Vec3f>(y - 1);
    const cv::Vec3f* mid = image.ptr<cv::Vec3f>(y);
    const cv::Vec3f* down = image.ptr<cv::Vec3f>(y + 1);
    const uint8_t* u0 = &usable[static_cast<size_t>(y - 1) * w];
    const uint8_t* u1 = u0 + w;
    const uint8_t* u2 = u1 + w;
    for (int x = 1; x + 1 < w; ++x) {
      if (!(u0[x - 1] & u0[x] & u0[x + 1] & u1[x - 1] & u1[x] & u1[x + 1] & u2[x - 1] & u2[x] &
            u2[x + 1])) {
        continue;
      }
      for (int c = 0; c < 3; ++c) {
        const double r = 4.0 * mid[x][c] -
                         2.0 * (up[x][c] + down[x][c] + mid[x - 1][c] + mid[x + 1][c]) +
                         up[x - 1][c] + up[x + 1][c] + down[x - 1][c] + down[x + 1][c];
        sum_abs[c] += std::abs(r);
      }
      ++n;
    }
  }
  if (n < kMinPixels) return NAN;
  const double scale = std::sqrt(M_PI / 2) / (6.0 * static_cast<double>(n));
  double var = 0;
  for (double s : sum_abs) var += std::pow(scale * s, 2) / 3;
  return std::sqrt(var);
}

double ReferenceNoisePsnr(double sigma) {
  if (!std::isfinite(sigma)) return NAN;
  if (sigma <= 0) return INFINITY;
  return -20 * std::log10(sigma);
}

}  // namespace relume::eval
