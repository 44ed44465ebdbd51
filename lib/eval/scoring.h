#pragma once
// Scores against a reference sequence's held-out views, as shared/data/README.md defines them.
//   Estimate: Eq. 4 at each ray-cast hit of the view, against <view>_real_linear.exr on the
//             pixels whose ground truth is unsaturated (max channel < 1): RMSE, PSNR (peak 1),
//             and the fraction of those pixels that have an estimate.
//   AR:       a composite against <view>_ar.png, PSNR (peak 255) over all pixels and over the
//             changed pixels: where a 9x9 Gaussian blur of max over channels |ar - real|
//             (8-bit values) exceeds 3.

#include <array>

#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "lib/core/radiance_field.h"
#include "lib/geometry/embree_scene.h"
#include "lib/geometry/pixel_rays.h"

namespace relume::eval {

struct EstimateScore {
  double rmse = 0, psnr = 0, coverage = 0;  // rmse and psnr NaN where nothing is covered
  size_t pixels = 0;                        // unsaturated ground-truth pixels
  // The same after the estimate is scaled by the per-channel gain that fits the truth best on
  // the covered pixels (least squares): a real camera's held-out frame has its own exposure and
  // white balance, which no estimator can know. The plain PSNR stays the headline.
  double psnr_aligned = 0;
  std::array<double, 3> aligned_gain_rgb = {1, 1, 1};  // truth / estimate
};

// The Eq. 4 estimate of a view: CV_32FC3 linear BGR, NaN where there is no hit or no estimate.
cv::Mat RenderEstimate(const geometry::EmbreeScene& room, const geometry::PixelRayTable& rays,
                       const Eigen::Isometry3d& world_from_camera,
                       const core::RadianceField& field);

EstimateScore ScoreEstimate(const cv::Mat& estimate_bgr, const cv::Mat& truth_linear_bgr);

struct ArScore {
  double psnr_all = 0, psnr_changed = 0;
  size_t changed_pixels = 0;
};

// CV_8UC1, 255 where inserting the objects changes the picture.
cv::Mat ChangedMask(const cv::Mat& ar_bgr8, const cv::Mat& real_bgr8);
ArScore ScoreAr(const cv::Mat& composite_bgr8, const cv::Mat& ar_bgr8, const cv::Mat& real_bgr8);

// |estimate - truth| (max over channels) as a colour heat map, 0 .. max_error; black where the
// truth is saturated, grey where there is no estimate.
cv::Mat ErrorHeatMap(const cv::Mat& estimate_bgr, const cv::Mat& truth_linear_bgr,
                     double max_error);

}  // namespace relume::eval
