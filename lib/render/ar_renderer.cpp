#include "lib/render/ar_renderer.h"

#include <chrono>
#include <stdexcept>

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
  max_view_change_deg_.clear();
  for (const auto& o : objects) {
    const core::MaterialType t = o.material.type;
    skip_filter_.push_back(t == core::MaterialType::kMirror);
    max_view_change_deg_.push_back(t == core::MaterialType::kMirror ? 0.0f
                                   : t == core::MaterialType::kGlossy
                                       ? params_.temporal_params.glossy_max_view_change_deg
                                       : 180.0f);
  }
  fit_.reset();
  next_fit_frame_ = 0;
  temporal_.Reset();
  envmap_.reset();
}

void ArRenderer::SetEmitters(std::shared_ptr<const core::EmitterSet> set) {
  if (emitters_ && set && emitters_->shared_set() == set) return;
  if (!emitters_ && (!set || set->empty())) return;
  emitters_ = set && !set->empty() ? std::make_unique<EmitterSampler>(*room_, set) : nullptr;
  // The light changed: what the history holds was lit by the old one.
  temporal_.Reset();
  envmap_.reset();
}

void ArRenderer::SetFrameGain(const Eigen::Vector3f& gain_rgb) {
  if (!gain_rgb.allFinite() || !(gain_rgb.array() > 0).all()) {
    throw std::invalid_argument("ArRenderer: the frame's gain must be finite and > 0");
  }
  gain_rgb_ = gain_rgb;
}

HdrCompensation ArRenderer::hdr() const {
  HdrCompensation h;
  h.tau_max = params_.fit.tau_max;
  if (emitters_ && !emitters_->empty()) return h;  // the emitters stand in for alpha_loss
  if (fit_ && fit_->alpha_identified) {
    h.enabled = true;
    h.alpha_loss = fit_->alpha_loss;
  }
  return h;
}

const char* ToString(DistantSource s) {
  return s == DistantSource::kEnvironmentMap ? "environment_map" : "field";
}
const char* ToString(EnvmapCentre c) {
  return c == EnvmapCentre::kObjects ? "objects" : "room_centre";
}
bool Parse(const std::string& text, DistantSource* out) {
  for (DistantSource s : {DistantSource::kField, DistantSource::kEnvironmentMap}) {
    if (text == ToString(s)) {
      *out = s;
      return true;
    }
  }
  return false;
}
bool Parse(const std::string& text, EnvmapCentre* out) {
  for (EnvmapCentre c : {EnvmapCentre::kRoomCentre, EnvmapCentre::kObjects}) {
    if (text == ToString(c)) {
      *out = c;
      return true;
    }
  }
  return false;
}

void ArRenderer::FitIfDue(const cv::Mat& background_bgr8,
                          const Eigen::Isometry3d& world_from_camera,
                          const core::RadianceField& field, uint64_t frame_index, ArFrame* out) {
  if (fit_ || frame_index < next_fit_frame_) return;
  const auto tf = std::chrono::steady_clock::now();
  cv::Mat linear, saturated;
  linearizer_->LinearizeImage(background_bgr8, &linear, &saturated);
  if (gain_rgb_ != Eigen::Vector3f::Ones()) {
    cv::divide(linear, cv::Scalar(gain_rgb_.z(), gain_rgb_.y(), gain_rgb_.x()), linear);
  }
  const auto obs = GatherHdrObservations(*scene_, field, *rays_, world_from_camera, linear,
                                         saturated, params_.fit);
  if (!obs.empty()) {
    const bool fit_alpha = params_.hdr && field.SaturatedModels(params_.fit.tau_max) > 0;
    fit_ = FitRhoAlpha(obs, params_.fit, fit_alpha);
    fit_->saturated_models = field.SaturatedModels(params_.fit.tau_max);
    out->fitted = true;
  } else {
    next_fit_frame_ = frame_index + 8;
  }
  out->fit_ms = Ms(tf);
}

const EnvironmentMap& ArRenderer::CurrentEnvironmentMap(
    const std::shared_ptr<const core::RadianceField>& field) {
  const HdrCompensation h = hdr();
  const bool same_field = !envmap_field_.expired() && !envmap_field_.owner_before(field) &&
                          !field.owner_before(envmap_field_);
  const bool same_hdr = h.enabled == envmap_hdr_.enabled &&
                        h.alpha_loss == envmap_hdr_.alpha_loss && h.tau_max == envmap_hdr_.tau_max;
  if (!envmap_ || !same_field || !same_hdr) {
    field->PrepareForQueries();
    Eigen::Vector3f centre;
    if (params_.envmap_centre == EnvmapCentre::kObjects) {
      centre = scene_->local_box().center();
    } else {
      Eigen::AlignedBox3f box;
      box.setEmpty();
      for (const auto& v : room_->vertices) box.extend(v);
      centre = box.center();
    }
    envmap_ = EnvironmentMap::Capture(scene_->room(), FieldRadiance(field, h), centre,
                                      params_.envmap_width, emitters_.get());
    envmap_field_ = field;
    envmap_hdr_ = h;
  }
  return *envmap_;
}

void ArRenderer::UseCalibration(const core::CameraCalibration& calib, int width, int height) {
  if (&calib != calibration_ || !rays_ || rays_->width() != width || rays_->height() != height) {
    calibration_ = &calib;
    rays_ = std::make_unique<geometry::PixelRayTable>(calib.intrinsics);
    linearizer_ = std::make_unique<io::ColorLinearizer>(calib);
  }
  if (rays_->width() != width || rays_->height() != height) {
    throw std::invalid_argument("ArRenderer: frame size differs from the calibration's");
  }
}

void ArRenderer::TraceAndFilter(const cv::Mat& background_bgr8,
                                const core::CameraCalibration& calib,
                                const Eigen::Isometry3d& world_from_camera, const RenderParams& rp,
                                const DistantRadiance& distant, const EmitterSampler* lights,
                                TemporalAccumulator* temporal, ArFrame* out) const {
  out->diff = RenderDifferential(*scene_, distant, *rays_, world_from_camera, rp, lights);
  out->render_ms = out->diff.stats.ms;
  out->traced = true;
  const auto td = std::chrono::steady_clock::now();
  out->added_filtered = out->diff.added;
  cv::Mat variance = out->diff.variance;
  if (params_.temporal) {
    out->added_filtered = temporal->Accumulate(out->added_filtered, out->diff, calib.intrinsics,
                                               world_from_camera, max_view_change_deg_, &variance);
  }
  if (params_.denoise) {
    ATrousParams atrous = params_.atrous;
    atrous.focal_px = static_cast<float>(core::MeanFocalPx(calib.intrinsics));
    out->added_filtered =
        ATrousFilter(out->added_filtered, out->diff, atrous, skip_filter_, &variance);
  }
  out->denoise_ms = Ms(td);
  out->composite_bgr8 = CompositeBgr8(background_bgr8, out->added_filtered, out->diff.M,
                                      out->diff.a, *linearizer_, gain_rgb_);
}

namespace {
// Light from nowhere, for a frame that only exercises the pipeline.
class NoRadiance final : public DistantRadiance {
 public:
  bool Radiance(const Eigen::Vector3f&, const Eigen::Vector3f&, const Eigen::Vector3f&,
                Eigen::Vector3f*) const override {
    return false;
  }
};
}  // namespace

double ArRenderer::Prepare(const core::CameraCalibration& calibration, int width, int height,
                           const Eigen::Isometry3d& world_from_camera) {
  const auto t0 = std::chrono::steady_clock::now();
  if (!scene_->has_virtual()) return 0.0;
  UseCalibration(calibration, width, height);
  const cv::Mat background(height, width, CV_8UC3, cv::Scalar::all(0));
  cv::Mat linear, saturated;  // what the HDR fit linearizes
  linearizer_->LinearizeImage(background, &linear, &saturated);
  ArFrame dry;
  TraceAndFilter(background, calibration, world_from_camera, params_.render, NoRadiance(), nullptr,
                 &temporal_, &dry);
  temporal_.Reset();  // keeps its buffers, drops the history
  return Ms(t0);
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
  field->PrepareForQueries();
  UseCalibration(calib, background_bgr8.cols, background_bgr8.rows);
  RenderParams rp = params_.render;
  rp.frame = frame_index;
  // With emitters the emitter fit has the local reflectance, and their radiance replaces the HDR
  // compensation; without, the local pixels give rho (and alpha_loss where models saturate).
  const bool lit = emitters_ && !emitters_->empty();
  if (!lit) FitIfDue(background_bgr8, world_from_camera, *field, frame_index, &out);
  if (params_.rho_fixed) {
    rp.rho = *params_.rho_fixed;
  } else if (lit) {
    rp.rho = emitters_->set().median_rho;
  } else if (fit_) {
    rp.rho = fit_->rho;
  }
  const FieldRadiance from_field(field, hdr());
  const DistantRadiance* distant = distant_override;
  if (!distant) {
    distant = params_.distant == DistantSource::kEnvironmentMap
                  ? static_cast<const DistantRadiance*>(&CurrentEnvironmentMap(field))
                  : &from_field;
  }
  // An environment map holds the emitters' light in its texels: no light is sampled beside it.
  const bool sample_lights = lit && distant == &from_field;
  TraceAndFilter(background_bgr8, calib, world_from_camera, rp, *distant,
                 sample_lights ? emitters_.get() : nullptr, &temporal_, &out);
  out.total_ms = Ms(t0);
  return out;
}

}  // namespace relume::render
