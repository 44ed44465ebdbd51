// The reference-noise estimate against images of known noise: a smooth image (which the mask
// cancels) plus Gaussian noise of a chosen sigma per channel.
#include "lib/eval/reference_noise.h"

#include <cmath>
#include <random>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

namespace relume::eval {
namespace {

// Shading quadratic along x and along y (the mask's null space), plus Gaussian noise.
cv::Mat Noisy(int w, int h, const cv::Vec3f& sigma, uint32_t seed) {
  cv::Mat im(h, w, CV_32FC3);
  std::mt19937 rng(seed);
  std::normal_distribution<float> n01(0.0f, 1.0f);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      const float u = static_cast<float>(x) / w, v = static_cast<float>(y) / h;
      const float base = 0.2f + 0.3f * u + 0.1f * v * v + 0.2f * u * u + 0.1f * u * v;
      for (int c = 0; c < 3; ++c)
        im.at<cv::Vec3f>(y, x)[c] = base * (1 + 0.1f * c) + sigma[c] * n01(rng);
    }
  }
  return im;
}

TEST(ReferenceNoise, RecoversTheSigmaOfGaussianNoiseOnSmoothShading) {
  for (const float s : {0.002f, 0.01f, 0.03f}) {
    const cv::Vec3f sigma(s, 2 * s, 0.5f * s);
    const double rms =
        std::sqrt((sigma[0] * sigma[0] + sigma[1] * sigma[1] + sigma[2] * sigma[2]) / 3);
    const double got = ReferenceNoiseSigma(Noisy(320, 240, sigma, 5));
    EXPECT_NEAR(got, rms, 0.02 * rms) << s;
    EXPECT_NEAR(ReferenceNoisePsnr(got), -20 * std::log10(rms), 0.2) << s;
  }
  // Without noise the shading alone reads as none: every term of it is in the mask's null space.
  EXPECT_LT(ReferenceNoiseSigma(Noisy(320, 240, {0, 0, 0}, 5)), 1e-5);
}

TEST(ReferenceNoise, LeavesOutSaturatedAndUnknownPixels) {
  const cv::Vec3f sigma(0.01f, 0.01f, 0.01f);
  cv::Mat im = Noisy(320, 240, sigma, 6);
  // A saturated lamp and a hole. The mask does not see a straight edge (it is constant along
  // one axis), so the lamp is round: its rim would read as a huge response.
  cv::circle(im, {130, 70}, 30, cv::Scalar(8, 8, 8), cv::FILLED);
  cv::circle(im, {45, 175}, 25, cv::Scalar(NAN, NAN, NAN), cv::FILLED);
  im.at<cv::Vec3f>(200, 250) = cv::Vec3f(-INFINITY, 0.3f, 0.3f);
  im.at<cv::Vec3f>(100, 250) = cv::Vec3f(0.3f, NAN, 0.3f);  // max() alone would let it in
  const double got = ReferenceNoiseSigma(im);
  EXPECT_NEAR(got, 0.01, 0.0002);
}

TEST(ReferenceNoise, TooFewPixelsOrNoNoiseAreNotANumber) {
  cv::Mat all_saturated(40, 40, CV_32FC3, cv::Scalar(2, 2, 2));
  EXPECT_TRUE(std::isnan(ReferenceNoiseSigma(all_saturated)));
  EXPECT_TRUE(std::isnan(ReferenceNoiseSigma(cv::Mat(2, 2, CV_32FC3, cv::Scalar(0.5, 0.5, 0.5)))));
  EXPECT_TRUE(std::isnan(ReferenceNoisePsnr(NAN)));
  EXPECT_EQ(ReferenceNoisePsnr(0), INFINITY);
  EXPECT_THROW(ReferenceNoiseSigma(cv::Mat(10, 10, CV_8UC3)), std::invalid_argument);
}

}  // namespace
}  // namespace relume::eval
