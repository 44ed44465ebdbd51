#pragma once
// Statistical outlier removal on a depth map (PCL's StatisticalOutlierRemoval, Rusu et al.
// 2008): each reading's mean distance to its k nearest neighbours in 3-D is compared with the
// distribution over the frame, and readings beyond mean + std_mul * sigma are removed (set to 0).
// Flying pixels at depth edges and isolated speckle are what it takes out before fusion.

#include <cstddef>

#include <opencv2/core.hpp>

#include "lib/core/camera_calibration.h"

namespace relume::geometry {

struct DepthOutlierParams {
  int k = 0;             // neighbours; 0 = off
  double std_mul = 2.0;  // sigma multiplier of the threshold
  int stride = 2;        // every stride-th reading (each axis) is tested; the rest follow it
};

// Throws core::ParamError naming the first parameter it cannot work with, and for k > 0 in a
// build without PCL.
void Validate(const DepthOutlierParams& params);

// Whether this build has PCL (and so the filter).
bool DepthOutlierFilterAvailable();

// Removes the outliers from depth_raw (CV_16UC1) in place; returns how many readings it removed.
size_t RemoveDepthOutliers(const DepthOutlierParams& params,
                           const core::CameraCalibration& calibration, cv::Mat* depth_raw);

}  // namespace relume::geometry
