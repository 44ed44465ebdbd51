#include "lib/geometry/surface_sampler.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include <tbb/parallel_for.h>
#include <opencv2/imgproc.hpp>

#include "lib/core/sample_flags.h"

namespace relume::geometry {

namespace {
Ray PixelRay(const Eigen::Matrix3f& R, const Eigen::Vector3f& o, const Eigen::Vector3f& dir) {
  return Ray{o, R * dir, 1e-4f, 1e30f};
}
// Per pixel, the smallest and largest measured depth within r pixels (raw units; no reading
// counts as neither).
void DepthRange(const cv::Mat& depth_raw, int r, cv::Mat* lo, cv::Mat* hi) {
  const cv::Mat k = cv::getStructuringElement(cv::MORPH_RECT, cv::Size(2 * r + 1, 2 * r + 1));
  cv::Mat filled = depth_raw.clone();
  filled.setTo(std::numeric_limits<uint16_t>::max(), depth_raw == 0);
  cv::erode(filled, *lo, k);
  cv::dilate(depth_raw, *hi, k);
}

// CV_8UC1, 255 at each saturated pixel (a channel at the top code) that lies within r pixels
// of one whose brightest channel's radiance is below dark_fraction of the top code's; empty
// where nothing saturates (a frame with no light in view costs one pass over it).
cv::Mat SaturationEdges(const cv::Mat& color_bgr8, const io::ColorLinearizer& lin, int r,
                        double dark_fraction) {
  int dark_code = 0;
  while (dark_code < 255 &&
         lin.Linear(static_cast<uint8_t>(dark_code)) < dark_fraction * lin.Linear(255)) {
    ++dark_code;
  }
  cv::Mat ch[3];
  cv::split(color_bgr8, ch);
  const cv::Mat brightest = cv::max(ch[0], cv::max(ch[1], ch[2]));
  const cv::Mat saturated = brightest == 255;
  if (cv::countNonZero(saturated) == 0) return cv::Mat();
  cv::Mat near_dark;
  cv::dilate(brightest < dark_code, near_dark,
             cv::getStructuringElement(cv::MORPH_RECT, cv::Size(2 * r + 1, 2 * r + 1)));
  return near_dark & saturated;
}

}  // namespace

void CastPixelRays(const EmbreeScene& scene, const PixelRayTable& table,
                   const Eigen::Isometry3d& world_from_camera, const std::vector<uint32_t>& pixels,
                   std::vector<Ray>* rays, std::vector<Hit>* hits) {
  const Eigen::Matrix3f R = world_from_camera.rotation().cast<float>();
  const Eigen::Vector3f o = world_from_camera.translation().cast<float>();
  rays->resize(pixels.size());
  hits->resize(pixels.size());
  tbb::parallel_for(tbb::blocked_range<size_t>(0, pixels.size(), 4096), [&](const auto& range) {
    for (size_t i = range.begin(); i != range.end(); ++i) {
      (*rays)[i] = PixelRay(R, o, table.Direction(pixels[i]));
    }
  });
  scene.Intersect(rays->data(), hits->data(), rays->size());
}

core::SurfaceSampleSet SampleSurface(const EmbreeScene& scene, const PixelRayTable& table,
                                     const io::ColorLinearizer& lin,
                                     const Eigen::Isometry3d& world_from_camera,
                                     const cv::Mat& color, const cv::Mat& depth_raw,
                                     double depth_scale, const SurfaceSamplerParams& p) {
  core::SurfaceSampleSet out;
  SampleSurface(scene, table, lin, world_from_camera, color, depth_raw, depth_scale, p, &out);
  return out;
}

void SampleSurface(const EmbreeScene& scene, const PixelRayTable& table,
                   const io::ColorLinearizer& lin, const Eigen::Isometry3d& world_from_camera,
                   const cv::Mat& color, const cv::Mat& depth_raw, double depth_scale,
                   const SurfaceSamplerParams& p, core::SurfaceSampleSet* out_set) {
  const int W = table.width(), H = table.height();
  if (color.cols != W || color.rows != H || color.type() != CV_8UC3) {
    throw std::invalid_argument("SampleSurface: colour must be CV_8UC3 of the calibration's size");
  }
  const bool have_depth = !depth_raw.empty();
  if (have_depth && (depth_raw.cols != W || depth_raw.rows != H || depth_raw.type() != CV_16UC1)) {
    throw std::invalid_argument("SampleSurface: depth must be CV_16UC1 of the calibration's size");
  }
  if (!world_from_camera.matrix().allFinite()) {
    throw std::invalid_argument("SampleSurface: pose is not finite");
  }
  if (p.pixel_stride < 1) throw std::invalid_argument("SampleSurface: pixel_stride must be >= 1");
  if (p.depth_edge_px < 0) throw std::invalid_argument("SampleSurface: depth_edge_px must be >= 0");
  if (p.saturation_edge_px < 0) {
    throw std::invalid_argument("SampleSurface: saturation_edge_px must be >= 0");
  }
  if (!(p.saturation_edge_dark >= 0 && p.saturation_edge_dark <= 1)) {
    throw std::invalid_argument("SampleSurface: saturation_edge_dark must be in [0, 1]");
  }
  const cv::Rect roi = p.roi.empty() ? cv::Rect(0, 0, W, H) : (p.roi & cv::Rect(0, 0, W, H));

  core::SurfaceSampleSet& out = *out_set;
  out.image_width = W;
  out.image_height = H;
  out.focal_px = core::MeanFocalPx(table.intrinsics());
  out.camera_centre_world = world_from_camera.translation();
  out.saturation_linear = lin.Linear(255);
  out.exposure_fixed = false;
  out.exposure_relative = 1;
  out.counts = {};
  out.pixel_index.clear();
  out.pixel_index.reserve(static_cast<size_t>((roi.height + p.pixel_stride - 1) / p.pixel_stride) *
                          ((roi.width + p.pixel_stride - 1) / p.pixel_stride));
  for (int v = roi.y; v < roi.y + roi.height; v += p.pixel_stride) {
    for (int u = roi.x; u < roi.x + roi.width; u += p.pixel_stride) {
      out.pixel_index.push_back(static_cast<uint32_t>(v * W + u));
    }
  }
  const size_t n = out.pixel_index.size();
  const Eigen::Matrix3f R = world_from_camera.rotation().cast<float>();
  const Eigen::Vector3f o = world_from_camera.translation().cast<float>();

  out.position_world.resize(n);
  out.normal_world.resize(n);
  out.radiance_linear.resize(n);
  out.flags.assign(n, 0);
  const double cos_grazing = std::cos(p.grazing_limit_deg * M_PI / 180.0);
  const bool weighted = p.grazing_weight_deg < 90.0;
  const float cos_weight = static_cast<float>(std::cos(p.grazing_weight_deg * M_PI / 180.0));
  if (weighted) {
    out.weight.assign(n, 1.0f);
  } else {
    out.weight.clear();
  }
  const auto* color_px = color.ptr<cv::Vec3b>(0);
  const auto* depth_px = have_depth ? depth_raw.ptr<uint16_t>(0) : nullptr;
  const bool edges = have_depth && p.depth_edge_px > 0;
  cv::Mat depth_lo, depth_hi;
  if (edges) DepthRange(depth_raw, p.depth_edge_px, &depth_lo, &depth_hi);
  const auto* lo_px = edges ? depth_lo.ptr<uint16_t>(0) : nullptr;
  const auto* hi_px = edges ? depth_hi.ptr<uint16_t>(0) : nullptr;
  const cv::Mat sat_edges =
      p.saturation_edge_px > 0
          ? SaturationEdges(color, lin, p.saturation_edge_px, p.saturation_edge_dark)
          : cv::Mat();
  const uint8_t* sat_edge_px = sat_edges.empty() ? nullptr : sat_edges.ptr<uint8_t>(0);
  // Fixed blocks, each with its own counts, summed in block order.
  constexpr size_t kBlock = 4096;
  std::vector<core::SampleCounts> block_counts((n + kBlock - 1) / kBlock);
  tbb::parallel_for(size_t{0}, block_counts.size(), [&](size_t blk) {
    core::SampleCounts& c = block_counts[blk];
    // Rays and hits for a chunk of the block on the stack: a frame's worth (22 MB at 640x480)
    // allocated and written per frame cost more than the ray-casting itself (room_a: 10-25 ms
    // against 2.5 ms in Embree).
    constexpr size_t kChunk = 256;
    Ray rays[kChunk];
    Hit hits[kChunk];
    const size_t block_end = std::min(n, (blk + 1) * kBlock);
    for (size_t i = blk * kBlock; i < block_end; ++i) {
      const size_t j = (i - blk * kBlock) % kChunk;
      if (j == 0) {
        const size_t m = std::min(kChunk, block_end - i);
        for (size_t k = 0; k < m; ++k) {
          rays[k] = PixelRay(R, o, table.Direction(out.pixel_index[i + k]));
        }
        scene.IntersectHere(rays, hits, m);
      }
      const uint32_t pix = out.pixel_index[i];
      uint8_t& f = out.flags[i];
      const Hit& h = hits[j];
      if (!h.valid()) {
        constexpr float kNan = std::numeric_limits<float>::quiet_NaN();
        out.position_world[i] = out.normal_world[i] = out.radiance_linear[i] =
            Eigen::Vector3f::Constant(kNan);
        f |= core::kSampleRejectNoHit;
        ++c.no_hit;
        continue;
      }
      const Eigen::Vector3f dir = rays[j].direction;
      Eigen::Vector3f n_w = h.Ng;
      if (n_w.dot(dir) > 0) n_w = -n_w;  // face the camera
      const Eigen::Vector3f x = rays[j].origin + h.t * dir;
      const cv::Vec3b bgr = color_px[pix];
      const Eigen::Vector3f L = lin.LinearRgb(bgr);
      out.position_world[i] = x;
      out.normal_world[i] = n_w;
      out.radiance_linear[i] = L;
      if (!x.allFinite() || !n_w.allFinite() || !L.allFinite()) {
        f |= core::kSampleRejectInvalid;
        ++c.invalid;
        continue;
      }
      const float cos_view = -n_w.dot(dir) / dir.norm();
      if (cos_view < cos_grazing) {
        f |= core::kSampleRejectGrazing;
        ++c.grazing;
        continue;
      }
      if (weighted && cos_view < cos_weight) out.weight[i] = cos_view / cos_weight;
      if (p.check_depth && have_depth) {
        const uint16_t raw = depth_px[pix];
        if (raw == 0) {
          ++c.no_depth;
        } else {
          const double measured_m = raw / depth_scale;
          const double cast_m = h.t;  // direction has z = 1 in the camera frame
          if (std::abs(measured_m - cast_m) >
              p.depth_tolerance_m + p.depth_tolerance_rel * cast_m) {
            f |= core::kSampleRejectDepthMismatch;
            ++c.depth_mismatch;
            continue;
          }
          if (edges && hi_px[pix] - lo_px[pix] > p.depth_edge_rel * raw) {
            f |= core::kSampleRejectDepthEdge;
            ++c.depth_edge;
            continue;
          }
        }
      }
      if (sat_edge_px && sat_edge_px[pix]) {
        f |= core::kSampleRejectSaturationEdge;
        ++c.saturation_edge;
        continue;
      }
      if (io::ColorLinearizer::Saturated(bgr)) {
        f |= core::kSampleSaturated;
        ++c.saturated;
      }
      ++c.used;
    }
  });
  out.counts.pixels = static_cast<uint32_t>(n);
  for (const core::SampleCounts& b : block_counts) out.counts += b;
}

}  // namespace relume::geometry
