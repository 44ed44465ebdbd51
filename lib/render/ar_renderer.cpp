#include "lib/render/ar_renderer.h"

#include <chrono>

#include "lib/render/compositor.h"

namespace relume::render {
namespace {
double Ms(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}
}  // namespace

ArRenderer::ArRenderer(std::shared_ptr<const core::TriangleMesh> room_world,
                       ArRendererParams params)
    : room_(std::move(room_world)), params_(params), temporal_(params.temporal_params) {
  Place({});
}

void ArRenderer::Place(const std::vector<core::VirtualObject>& objects) {
  scene_ = std::make_unique<ArScene>(room_, objects, params_.local_margin);
  skip_filter_.clear();
  for (const auto& o : objects) skip_filter_.push_back(o.material.type == core::MaterialType::kMirror);
  fit_.reset();
  next_fit_frame_ = 0;
  temporal_.Reset();
}

HdrCompensation ArRenderer::hdr() const {
  HdrCompensation h;
  h.tau_max = params_.fit.tau_max;
  if (fit_ && fit_->alpha_identified) {
    h.enabled = true;
    h.alpha_loss = fit_->alpha_loss;
  }
  return h;
}

ArFrame ArRenderer::Render(const cv::Mat& background_bgr8, const core::CameraCalibration& calib,
                           const Eigen::Isometry3d& world_from_camera,
                           const std::shared_ptr<const core::RadianceField>& field,
                           uint64_t frame_index, const DistantRadiance* distant_override) {
  const auto t0 = std::chrono::steady_clock::now();
  ArFrame out;
  if (!scene_->has_virtual() || !field) {
    out.composite_bgr8 = background_bgr8;
    out.total_ms = Ms(t0);
    return out;
  }
  if (&calib != calibration_ || !rays_ || rays_->width() != background_bgr8.cols ||
      rays_->height() != background_bgr8.rows) {
    calibration_ = &calib;
    rays_ = std::make_unique<geometry::PixelRayTable>(calib.intrinsics);
    linearizer_ = std::make_unique<io::ColorLinearizer>(calib);
  }
  if (rays_->width() != background_bgr8.cols || rays_->height() != background_bgr8.rows) {
    throw std::invalid_argument("ArRenderer: frame size differs from the calibration's");
  }
  RenderParams rp = params_.render;
  rp.frame = frame_index;
  if (!fit_ && frame_index >= next_fit_frame_) {
    const auto tf = std::chrono::steady_clock::now();
    cv::Mat linear, saturated;
    linearizer_->LinearizeImage(background_bgr8, &linear, &saturated);
    const auto obs = GatherHdrObservations(*scene_, *field, *rays_, world_from_camera, linear,
                                           saturated, params_.fit);
    if (!obs.empty()) {
      const bool fit_alpha = params_.hdr && field->SaturatedModels(params_.fit.tau_max) > 0;
      fit_ = FitRhoAlpha(obs, params_.fit, fit_alpha);
      fit_->saturated_models = field->SaturatedModels(params_.fit.tau_max);
      out.fitted = true;
    } else {
      next_fit_frame_ = frame_index + 8;
    }
    out.fit_ms = Ms(tf);
  }
  if (params_.rho_fixed) {
    rp.rho = *params_.rho_fixed;
  } else if (fit_) {
    rp.rho = fit_->rho;
  }
  const FieldRadiance distant(field, hdr());
  out.diff = RenderDifferential(*scene_, distant_override ? *distant_override : distant, *rays_,
                                world_from_camera, rp);
  out.render_ms = out.diff.stats.ms;
  out.traced = true;
  const auto td = std::chrono::steady_clock::now();
  out.added_filtered = out.diff.added;
  if (params_.temporal) {
    out.added_filtered =
        temporal_.Accumulate(out.added_filtered, out.diff, calib.intrinsics, world_from_camera);
  }
  if (params_.denoise) {
    ATrousParams atrous = params_.atrous;
    atrous.focal_px = static_cast<float>(0.5 * (calib.intrinsics.fx + calib.intrinsics.fy));
    out.added_filtered = ATrousFilter(out.added_filtered, out.diff, atrous, skip_filter_);
  }
  out.denoise_ms = Ms(td);
  out.composite_bgr8 =
      CompositeBgr8(background_bgr8, out.added_filtered, out.diff.M, out.diff.a, *linearizer_);
  out.total_ms = Ms(t0);
  return out;
}

}  // namespace relume::render
