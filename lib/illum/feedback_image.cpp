#include "lib/illum/feedback_image.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "lib/core/param_error.h"
#include "lib/core/sample_flags.h"

namespace relume::illum {

namespace {

constexpr float kNan = std::numeric_limits<float>::quiet_NaN();
constexpr size_t kBlock = 8192;  // samples a task

bool Usable(const core::SurfaceSampleSet& set, size_t i) {
  return !(set.flags[i] & core::kSampleRejectMask);
}

// L is RGB, in the field's units; gain_bgr takes it to the image's.
void WritePixel(uint32_t p, const Eigen::Vector3f& L, float c, const Eigen::Vector3f& gain_bgr,
                float* bgr, float* conf) {
  bgr[3 * size_t{p}] = L.z() * gain_bgr[0];
  bgr[3 * size_t{p} + 1] = L.y() * gain_bgr[1];
  bgr[3 * size_t{p} + 2] = L.x() * gain_bgr[2];
  conf[p] = c;
}

// A sample's pixel row, followed from sample to sample (a ray-caster's come in pixel order): a
// division only where the order jumps back or ahead.
class RowFollower {
 public:
  explicit RowFollower(uint32_t width) : w_(width) {}
  // The row of pixel p; column() is then p's column.
  uint32_t Row(uint32_t p) {
    if (p < start_ || p - start_ >= 2 * w_) {
      y_ = p / w_;
      start_ = y_ * w_;
    } else if (p - start_ >= w_) {
      ++y_;
      start_ += w_;
    }
    column_ = p - start_;
    return y_;
  }
  uint32_t column() const { return column_; }

 private:
  uint32_t w_, y_ = 0, start_ = 0, column_ = 0;
};

}  // namespace

void Validate(const FeedbackImageParams& p) {
  if (p.stride < 1 || p.stride > 64) throw core::ParamError("stride", "must be in [1, 64]");
  if (!(p.same_surface_deg > 0 && p.same_surface_deg < 90)) {
    throw core::ParamError("same_surface_deg", "must be in (0, 90)");
  }
  if (p.query.tile_points < 1) throw core::ParamError("tile_points", "must be >= 1");
}

namespace {
FeedbackImageParams Checked(const FeedbackImageParams& p) {
  Validate(p);
  return p;
}
}  // namespace

FeedbackImage::FeedbackImage(FeedbackImageParams params)
    : params_(Checked(params)),
      cos_same_(static_cast<float>(std::cos(params_.same_surface_deg * M_PI / 180.0))),
      query_(params_.query) {}

void FeedbackImage::Make(const IlluminationField& field, const core::SurfaceSampleSet& set,
                         float* estimate_bgr, float* confidence, const Eigen::Vector3f& gain_rgb) {
  const int w = set.image_width, h = set.image_height;
  if (w <= 0 || h <= 0) {
    throw std::invalid_argument("FeedbackImage: image size " + std::to_string(w) + "x" +
                                std::to_string(h));
  }
  if (!(gain_rgb.allFinite() && gain_rgb.minCoeff() > 0)) {
    throw std::invalid_argument("FeedbackImage: gain (" + std::to_string(gain_rgb[0]) + ", " +
                                std::to_string(gain_rgb[1]) + ", " + std::to_string(gain_rgb[2]) +
                                ") is not finite and positive");
  }
  const Eigen::Vector3f gain_bgr = gain_rgb.reverse();
  const size_t n = set.size();
  const uint64_t pixels = uint64_t(w) * uint64_t(h);
  if (set.position_world.size() != n || set.normal_world.size() != n || set.flags.size() != n) {
    throw std::invalid_argument("FeedbackImage: the sample set's arrays differ in length");
  }
  for (size_t i = 0; i < n; ++i) {
    if (set.pixel_index[i] >= pixels) {
      throw std::invalid_argument("FeedbackImage: sample " + std::to_string(i) + " has pixel " +
                                  std::to_string(set.pixel_index[i]) + ", outside the " +
                                  std::to_string(w) + "x" + std::to_string(h) + " image");
    }
  }
  tbb::parallel_for(tbb::blocked_range<size_t>(0, pixels, 1 << 15), [&](const auto& r) {
    std::fill(estimate_bgr + 3 * r.begin(), estimate_bgr + 3 * r.end(), kNan);
    std::fill(confidence + r.begin(), confidence + r.end(), kNan);
  });
  queried_ = blended_ = 0;
  const int k = params_.stride;
  points_.clear();
  if (k == 1) {
    // A rejected sample is asked too, which costs less than gathering the others, and left NaN.
    query_.RunToImages(
        field, set.position_world.data(), set.normal_world.data(), set.pixel_index.data(), n, w, h,
        {estimate_bgr, confidence, set.flags.data(), core::kSampleRejectMask, gain_rgb});
    queried_ = n;
    return;
  }
  // The anchors, row by row: in pixel order, as the tile query takes them fastest.
  const int aw = (w - 1) / k + 1, ah = (h - 1) / k + 1;
  anchor_at_.assign(size_t(aw) * ah, -1);
  // Per column and row: its anchor column (row) and its share of the next one.
  column_.resize(size_t(w));
  row_.resize(size_t(h));
  for (int x = 0; x < w; ++x) column_[x] = {x / k, static_cast<float>(x % k) / k};
  for (int y = 0; y < h; ++y) row_[y] = {y / k, static_cast<float>(y % k) / k};
  tbb::parallel_for(tbb::blocked_range<size_t>(0, n, kBlock), [&](const auto& r) {
    RowFollower rows(static_cast<uint32_t>(w));
    for (size_t i = r.begin(); i != r.end(); ++i) {
      if (!Usable(set, i)) continue;
      const Cell cy = row_[rows.Row(set.pixel_index[i])], cx = column_[rows.column()];
      if (cx.frac == 0 && cy.frac == 0) {
        anchor_at_[size_t(cy.anchor) * aw + cx.anchor] = static_cast<int32_t>(i);
      }
    }
  });
  for (int32_t& a : anchor_at_) {
    if (a < 0) continue;
    points_.push_back(static_cast<uint32_t>(a));
    a = static_cast<int32_t>(points_.size() - 1);
  }
  QueryGathered(field, set, gain_bgr, estimate_bgr, confidence);
  anchor_L_.swap(L_);
  anchor_conf_.swap(conf_);
  Blend(set, gain_bgr, estimate_bgr, confidence);
  points_.clear();
  for (const std::vector<uint32_t>& u : unblended_)
    points_.insert(points_.end(), u.begin(), u.end());
  QueryGathered(field, set, gain_bgr, estimate_bgr, confidence);
}

void FeedbackImage::QueryGathered(const IlluminationField& field, const core::SurfaceSampleSet& set,
                                  const Eigen::Vector3f& gain_bgr, float* estimate_bgr,
                                  float* confidence) {
  const size_t m = points_.size();
  x_.resize(m);
  n_.resize(m);
  pixel_.resize(m);
  L_.resize(m);
  conf_.resize(m);
  tbb::parallel_for(tbb::blocked_range<size_t>(0, m, kBlock), [&](const auto& r) {
    for (size_t j = r.begin(); j != r.end(); ++j) {
      const uint32_t i = points_[j];
      x_[j] = set.position_world[i];
      n_[j] = set.normal_world[i];
      pixel_[j] = set.pixel_index[i];
    }
  });
  query_.Run(field, x_.data(), n_.data(), pixel_.data(), m, set.image_width, set.image_height,
             L_.data(), conf_.data());
  tbb::parallel_for(tbb::blocked_range<size_t>(0, m, kBlock), [&](const auto& r) {
    for (size_t j = r.begin(); j != r.end(); ++j) {
      WritePixel(pixel_[j], L_[j], conf_[j], gain_bgr, estimate_bgr, confidence);
    }
  });
  queried_ += m;
}

void FeedbackImage::Blend(const core::SurfaceSampleSet& set, const Eigen::Vector3f& gain_bgr,
                          float* estimate_bgr, float* confidence) {
  const int w = set.image_width, h = set.image_height, k = params_.stride;
  const int aw = (w - 1) / k + 1, ah = (h - 1) / k + 1;
  const float inv_f2 = static_cast<float>(1 / std::max(1e-18, set.focal_px * set.focal_px));
  const float reach2 = 16.0f * static_cast<float>(k * k);  // a few strides, in footprints^2
  const Eigen::Vector3f camera = set.camera_centre_world.cast<float>();
  // Whether the point (x, n) at squared footprint fp2 and anchor a lie on one surface: normals
  // within same_surface_deg, a within a footprint of x's tangent plane and a few strides of x.
  // x_ and n_ still hold the anchors' points, in their order.
  auto same = [&](const Eigen::Vector3f& x, const Eigen::Vector3f& n, float fp2, int32_t a) {
    const Eigen::Vector3f d = x_[a] - x;
    const float off = n.dot(d);
    return n_[a].dot(n) >= cos_same_ && off * off <= fp2 && d.squaredNorm() <= reach2 * fp2;
  };
  auto answered = [&](int32_t a) { return a >= 0 && std::isfinite(anchor_L_[a].x()); };
  auto anchor = [&](int gx, int gy) {
    return gx < aw && gy < ah ? anchor_at_[size_t(gy) * aw + gx] : int32_t{-1};
  };
  // Per cell of four anchors (its top left one's entry): which of its blends may be made, those
  // along its top edge (bit 0), its left edge (bit 1) and inside it (bit 2), where each anchor
  // the blend takes has an answer and lies on the top left one's surface.
  cell_blends_.resize(size_t(aw) * ah);
  tbb::parallel_for(tbb::blocked_range<int>(0, ah, 8), [&](const auto& r) {
    for (int gy = r.begin(); gy != r.end(); ++gy) {
      for (int gx = 0; gx < aw; ++gx) {
        const int32_t A = anchor(gx, gy);
        uint8_t bits = 0;
        if (answered(A)) {
          const float fp2 = (x_[A] - camera).squaredNorm() * inv_f2;
          auto joins = [&](int32_t a) { return answered(a) && same(x_[A], n_[A], fp2, a); };
          const bool top = joins(anchor(gx + 1, gy)), left = joins(anchor(gx, gy + 1));
          bits = uint8_t(top) | uint8_t(left) << 1 |
                 uint8_t(top && left && joins(anchor(gx + 1, gy + 1))) << 2;
        }
        cell_blends_[size_t(gy) * aw + gx] = bits;
      }
    }
  });
  const size_t n = set.size();
  const size_t blocks = (n + kBlock - 1) / kBlock;
  unblended_.resize(blocks);
  std::vector<size_t> blended(blocks, 0);
  tbb::parallel_for(tbb::blocked_range<size_t>(0, blocks, 1), [&](const auto& r) {
    for (size_t b = r.begin(); b != r.end(); ++b) {
      std::vector<uint32_t>& out = unblended_[b];
      out.clear();
      RowFollower rows(static_cast<uint32_t>(w));
      for (size_t i = b * kBlock; i < std::min(n, (b + 1) * kBlock); ++i) {
        if (!Usable(set, i)) continue;
        const uint32_t p = set.pixel_index[i];
        const Cell cy = row_[rows.Row(p)], cx = column_[rows.column()];
        if (cx.frac == 0 && cy.frac == 0) continue;  // an anchor
        const size_t g = size_t(cy.anchor) * aw + cx.anchor;
        const uint8_t need = cy.frac == 0 ? 1 : cx.frac == 0 ? 2 : 4;
        const Eigen::Vector3f& xi = set.position_world[i];
        const Eigen::Vector3f& ni = set.normal_world[i];
        const float fp2 = (xi - camera).squaredNorm() * inv_f2;
        if (!(cell_blends_[g] & need) || !std::isfinite(fp2) || !same(xi, ni, fp2, anchor_at_[g])) {
          out.push_back(static_cast<uint32_t>(i));
          continue;
        }
        Eigen::Vector3f L = Eigen::Vector3f::Zero();
        float c = 0;
        for (int corner = 0; corner < 4; ++corner) {
          const int dx = corner & 1, dy = corner >> 1;
          const float wt = (dx ? cx.frac : 1 - cx.frac) * (dy ? cy.frac : 1 - cy.frac);
          if (wt == 0) continue;
          const int32_t a = anchor(cx.anchor + dx, cy.anchor + dy);
          L += wt * anchor_L_[a];
          c += wt * anchor_conf_[a];
        }
        WritePixel(p, L, c, gain_bgr, estimate_bgr, confidence);
        ++blended[b];
      }
    }
  });
  for (size_t b : blended) blended_ += b;
}

}  // namespace relume::illum
