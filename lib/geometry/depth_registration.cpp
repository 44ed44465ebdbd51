#include "lib/geometry/depth_registration.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

namespace relume::geometry {
namespace {

// A footprint wider than this many colour pixels is a point almost on the colour camera, or
// behind a wide lens's valid field: it is dropped rather than painted over the image.
constexpr double kMaxFootprintPx = 16;
// Readings within this share of each other are one surface.
constexpr double kSameSurface = 0.05;

bool SameDepthCamera(const core::CameraCalibration& a, const core::CameraCalibration& b) {
  auto same = [](const core::CameraIntrinsics& p, const core::CameraIntrinsics& q) {
    return p.width == q.width && p.height == q.height && p.fx == q.fx && p.fy == q.fy &&
           p.cx == q.cx && p.cy == q.cy && p.distortion == q.distortion;
  };
  return same(a.intrinsics, b.intrinsics) && a.depth_scale == b.depth_scale &&
         a.depth_camera.has_value() == b.depth_camera.has_value() &&
         (!a.depth_camera ||
          (same(a.depth_camera->intrinsics, b.depth_camera->intrinsics) &&
           a.depth_camera->color_from_depth.matrix() == b.depth_camera->color_from_depth.matrix()));
}

// ceil(x) for x clamped to [-1, n + 1] (std::ceil is a libm call without SSE4.1).
int Ceil(double x, int n) {
  x = std::clamp(x, -1.0, n + 1.0);
  const int i = static_cast<int>(x);  // toward zero
  return i + (i < x);
}

void FetchMin(std::atomic<uint32_t>* cell, uint32_t v) {
  uint32_t old = cell->load(std::memory_order_relaxed);
  while (v < old && !cell->compare_exchange_weak(old, v, std::memory_order_relaxed)) {
  }
}

// The depth at corner (cu, cv), between pixels cu - 1, cu and rows cv - 1, cv: the mean of the
// readings there on the same surface as `own` (within kSameSurface of it). Neighbours on one
// surface then share their corners, and their footprints tile the colour image without gaps
// however the surface is slanted; across a depth edge each side keeps its own.
double CornerDepth(const cv::Mat& depth_raw, int cu, int cv, uint16_t own) {
  double sum = 0;
  int n = 0;
  for (int v = std::max(0, cv - 1); v <= std::min(depth_raw.rows - 1, cv); ++v) {
    const uint16_t* row = depth_raw.ptr<uint16_t>(v);
    for (int u = std::max(0, cu - 1); u <= std::min(depth_raw.cols - 1, cu); ++u) {
      if (row[u] != 0 && std::abs(static_cast<double>(row[u]) - own) <= kSameSurface * own) {
        sum += row[u];
        ++n;
      }
    }
  }
  return sum / n;  // own is among them
}

}  // namespace

Eigen::Vector2d ProjectToPixel(const core::CameraIntrinsics& k, const Eigen::Vector3d& p) {
  double x = p.x() / p.z(), y = p.y() / p.z();
  const std::vector<double>& d = k.distortion;
  if (!d.empty()) {
    auto c = [&](size_t i) { return i < d.size() ? d[i] : 0.0; };
    const double r2 = x * x + y * y, r4 = r2 * r2, r6 = r4 * r2;
    const double radial =
        (1 + c(0) * r2 + c(1) * r4 + c(4) * r6) / (1 + c(5) * r2 + c(6) * r4 + c(7) * r6);
    const double xd =
        x * radial + 2 * c(2) * x * y + c(3) * (r2 + 2 * x * x) + c(8) * r2 + c(9) * r4;
    const double yd =
        y * radial + c(2) * (r2 + 2 * y * y) + 2 * c(3) * x * y + c(10) * r2 + c(11) * r4;
    x = xd;
    y = yd;
  }
  return {k.fx * x + k.cx, k.fy * y + k.cy};
}

void DepthRegistrar::UseCalibration(const core::CameraCalibration& c) {
  if (calibration_ && SameDepthCamera(*calibration_, c)) return;
  if (c.intrinsics.distortion.size() > 12) {
    throw std::invalid_argument(c.source +
                                ": depth registration: the colour camera's tilted-sensor "
                                "distortion (14 coefficients) is not supported");
  }
  core::CameraIntrinsics k = c.depth_camera->intrinsics;
  centres_ = std::make_unique<PixelRayTable>(k);
  k.width += 1;
  k.height += 1;
  k.cx += 0.5;
  k.cy += 0.5;
  corners_ = std::make_unique<PixelRayTable>(k);
  corner_px_.assign(static_cast<size_t>(c.intrinsics.width + 1) * (c.intrinsics.height + 1),
                    Eigen::Vector2f::Zero());
  z_buffer_ = std::make_unique<std::atomic<uint32_t>[]>(static_cast<size_t>(c.intrinsics.width) *
                                                        c.intrinsics.height);
  calibration_ = std::make_unique<core::CameraCalibration>(c);
}

const cv::Mat& DepthRegistrar::InColor(const cv::Mat& depth_raw, const core::CameraCalibration& c) {
  if (depth_raw.empty() || !c.depth_camera) return depth_raw;
  const int W = c.intrinsics.width, H = c.intrinsics.height;
  if (depth_raw.type() != CV_16UC1 || depth_raw.cols != W || depth_raw.rows != H) {
    throw std::invalid_argument(c.source + ": depth registration: expected a " + std::to_string(W) +
                                "x" + std::to_string(H) + " CV_16UC1 depth map, got " +
                                std::to_string(depth_raw.cols) + "x" +
                                std::to_string(depth_raw.rows));
  }
  UseCalibration(c);
  const Eigen::Matrix3d R = c.depth_camera->color_from_depth.linear();
  const Eigen::Vector3d t = c.depth_camera->color_from_depth.translation();
  const double scale = c.depth_scale;
  const core::CameraIntrinsics& color = c.intrinsics;

  std::atomic<uint32_t>* z_buffer = z_buffer_.get();
  for (size_t i = 0; i < static_cast<size_t>(W) * H; ++i) {
    z_buffer[i].store(std::numeric_limits<uint32_t>::max(), std::memory_order_relaxed);
  }

  // Corners where every reading around is on one surface are shared by its pixels: projected
  // once here. The others (at depth edges, holes, behind the colour camera) are NaN, and each
  // pixel beside them projects its own.
  const int CW = W + 1;
  tbb::parallel_for(tbb::blocked_range<int>(0, H + 1, 8), [&](const tbb::blocked_range<int>& rows) {
    for (int cv = rows.begin(); cv < rows.end(); ++cv) {
      for (int cu = 0; cu <= W; ++cu) {
        double sum = 0, lo = 65536, hi = 0;
        int n = 0;
        for (int v = std::max(0, cv - 1); v <= std::min(H - 1, cv); ++v) {
          const uint16_t* row = depth_raw.ptr<uint16_t>(v);
          for (int u = std::max(0, cu - 1); u <= std::min(W - 1, cu); ++u) {
            if (row[u] == 0) continue;
            sum += row[u];
            lo = std::min<double>(lo, row[u]);
            hi = std::max<double>(hi, row[u]);
            ++n;
          }
        }
        Eigen::Vector2f& out = corner_px_[static_cast<size_t>(cv) * CW + cu];
        out.setConstant(std::numeric_limits<float>::quiet_NaN());
        if (n == 0 || hi - lo > kSameSurface * lo) continue;
        const Eigen::Vector3d p =
            R * (sum / n / scale * corners_->Direction(cu, cv).cast<double>()) + t;
        if (p.z() > 0) out = ProjectToPixel(color, p).cast<float>();
      }
    }
  });

  tbb::parallel_for(tbb::blocked_range<int>(0, H, 8), [&](const tbb::blocked_range<int>& rows) {
    for (int v = rows.begin(); v < rows.end(); ++v) {
      const uint16_t* in = depth_raw.ptr<uint16_t>(v);
      for (int u = 0; u < W; ++u) {
        if (in[u] == 0) continue;
        const double z_m = in[u] / scale;
        const double z_color_m =
            z_m * R.row(2).dot(centres_->Direction(u, v).cast<double>()) + t.z();
        if (!(z_color_m > 0)) continue;
        const double raw = z_color_m * scale + 0.5;  // rounded by the cast below
        if (!(raw >= 1 && raw < 65536)) continue;
        double x0 = std::numeric_limits<double>::infinity(), y0 = x0, x1 = -x0, y1 = -x0;
        bool in_front = true;
        for (int corner = 0; corner < 4; ++corner) {
          const int cu = u + (corner & 1), cv = v + (corner >> 1);
          Eigen::Vector2d px = corner_px_[static_cast<size_t>(cv) * CW + cu].cast<double>();
          if (std::isnan(px.x())) {
            const double z_corner_m = CornerDepth(depth_raw, cu, cv, in[u]) / scale;
            const Eigen::Vector3d p =
                R * (z_corner_m * corners_->Direction(cu, cv).cast<double>()) + t;
            if (!(p.z() > 0)) in_front = false;
            px = ProjectToPixel(color, p);
          }
          x0 = std::min(x0, px.x());
          x1 = std::max(x1, px.x());
          y0 = std::min(y0, px.y());
          y1 = std::max(y1, px.y());
        }
        if (!in_front || !std::isfinite(x0 + x1 + y0 + y1) || x1 - x0 > kMaxFootprintPx ||
            y1 - y0 > kMaxFootprintPx) {
          continue;
        }
        // Colour pixel i covers [i - 0.5, i + 0.5): its centre i lies in [x0, x1).
        const int i0 = std::max(0, Ceil(x0, W)), i1 = std::min(W - 1, Ceil(x1, W) - 1);
        const int j0 = std::max(0, Ceil(y0, H)), j1 = std::min(H - 1, Ceil(y1, H) - 1);
        for (int j = j0; j <= j1; ++j) {
          for (int i = i0; i <= i1; ++i) {
            FetchMin(&z_buffer[static_cast<size_t>(j) * W + i], static_cast<uint32_t>(raw));
          }
        }
      }
    }
  });

  registered_.create(H, W, CV_16UC1);
  tbb::parallel_for(tbb::blocked_range<int>(0, H, 32), [&](const tbb::blocked_range<int>& rows) {
    for (int v = rows.begin(); v < rows.end(); ++v) {
      uint16_t* out = registered_.ptr<uint16_t>(v);
      for (int u = 0; u < W; ++u) {
        const uint32_t z = z_buffer[static_cast<size_t>(v) * W + u].load(std::memory_order_relaxed);
        out[u] = z == std::numeric_limits<uint32_t>::max() ? 0 : static_cast<uint16_t>(z);
      }
    }
  });
  return registered_;
}

}  // namespace relume::geometry
