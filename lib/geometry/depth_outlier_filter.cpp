#include "lib/geometry/depth_outlier_filter.h"

#include <cmath>
#include <vector>

#include "lib/core/param_error.h"

#ifdef RELUME_HAVE_PCL
#include <pcl/filters/statistical_outlier_removal.h>
#include <pcl/point_types.h>
#endif

namespace relume::geometry {

bool DepthOutlierFilterAvailable() {
#ifdef RELUME_HAVE_PCL
  return true;
#else
  return false;
#endif
}

void Validate(const DepthOutlierParams& p) {
  if (p.k < 0) throw core::ParamError("outlier_k", "must be >= 0 (0 = off)");
  if (!(p.std_mul > 0) || !std::isfinite(p.std_mul)) {
    throw core::ParamError("outlier_std", "must be finite and > 0");
  }
  if (p.stride < 1) throw core::ParamError("outlier_stride", "must be >= 1");
  if (p.k > 0 && !DepthOutlierFilterAvailable()) {
    throw core::ParamError("outlier_k", "needs PCL (libpcl-dev), which this build lacks");
  }
}

size_t RemoveDepthOutliers(const DepthOutlierParams& p, const core::CameraCalibration& c,
                           cv::Mat* depth_raw) {
  Validate(p);
  if (p.k == 0 || depth_raw->empty()) return 0;
#ifdef RELUME_HAVE_PCL
  const auto& K = c.intrinsics;
  pcl::PointCloud<pcl::PointXYZ>::Ptr cloud(new pcl::PointCloud<pcl::PointXYZ>);
  std::vector<cv::Point> where;
  for (int v = 0; v < depth_raw->rows; v += p.stride) {
    const uint16_t* row = depth_raw->ptr<uint16_t>(v);
    for (int u = 0; u < depth_raw->cols; u += p.stride) {
      if (row[u] == 0) continue;
      const float z = static_cast<float>(row[u] / c.depth_scale);
      cloud->push_back(pcl::PointXYZ(static_cast<float>((u - K.cx) * z / K.fx),
                                     static_cast<float>((v - K.cy) * z / K.fy), z));
      where.emplace_back(u, v);
    }
  }
  if (cloud->size() <= static_cast<size_t>(p.k)) return 0;
  pcl::StatisticalOutlierRemoval<pcl::PointXYZ> sor(/*extract_removed_indices=*/true);
  sor.setInputCloud(cloud);
  sor.setMeanK(p.k);
  sor.setStddevMulThresh(p.std_mul);
  pcl::PointCloud<pcl::PointXYZ> kept;
  sor.filter(kept);
  size_t removed = 0;
  for (int i : *sor.getRemovedIndices()) {
    const cv::Point& at = where[static_cast<size_t>(i)];
    // The tested reading's stride x stride cell follows its verdict.
    const cv::Rect cell =
        cv::Rect(at.x, at.y, p.stride, p.stride) & cv::Rect(0, 0, depth_raw->cols, depth_raw->rows);
    cv::Mat block = (*depth_raw)(cell);
    removed += static_cast<size_t>(cv::countNonZero(block));
    block.setTo(0);
  }
  return removed;
#else
  (void)c;
  return 0;
#endif
}

}  // namespace relume::geometry
