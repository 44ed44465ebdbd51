#pragma once
// The noise a held-out reference carries itself, for reading a PSNR against it: a camera's frame,
// or a path tracer's at finite samples (room_a and room_c's at 256), is truth plus noise, and an
// estimate scored against it pays that noise as error, however exact it is. An exact estimate
// would read about ReferenceNoisePsnr.
//
// sigma is Immerkaer's estimator ("Fast noise variance estimation", CVIU 64(2), 1996): the mean
// absolute response to the 3x3 mask
//     [ 1 -2  1]
//     [-2  4 -2]      (the second difference along x of the second difference along y: it is
//     [ 1 -2  1]       0 on any image g(x) + h(y) and on any image linear along x or along y)
// times sqrt(pi / 2) / 6, which is sigma for Gaussian noise; per channel, over the pixels whose
// 3x3 neighbourhood is finite and unsaturated (max channel < 1, as ScoreEstimate counts), then
// the RMS of the three channels. Texture and edges at the pixel scale add to the response, so on
// a textured image it overstates the noise and the PSNR reads low; noise heavier-tailed than a
// Gaussian (a path tracer's fireflies) makes it read high.

#include <opencv2/core.hpp>

namespace relume::eval {

// CV_32FC3 linear BGR (NaN or Inf where unknown). NaN when fewer than 100 pixels qualify.
double ReferenceNoiseSigma(const cv::Mat& linear_bgr);

// 10 log10(1 / sigma^2): the PSNR (peak 1) of the noise alone; +Inf for sigma 0, NaN for NaN.
double ReferenceNoisePsnr(double sigma);

}  // namespace relume::eval
