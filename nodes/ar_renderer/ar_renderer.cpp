#include "nodes/ar_renderer/ar_renderer.h"

#include <algorithm>
#include <fstream>
#include <iostream>

#include <nlohmann/json.hpp>

#include "lib/core/stats.h"
#include "lib/eval/report.h"
#include "lib/geometry/mesh_io.h"
#include "lib/graph/node_registry.h"

namespace relume::nodes {

ArRendererNode::ArRendererNode(const graph::NodeConfig& config)
    : Node(config),
      image_out_(DeclareOutput<msgs::ImageMsg>("image", "the AR frame, camera codes")),
      mask_M_out_(DeclareOutput<msgs::ImageMsg>("mask_M", "virtual object coverage M")),
      mask_a_out_(DeclareOutput<msgs::ImageMsg>("mask_a", "local region coverage a")),
      stats_out_(
          DeclareOutput<msgs::ArFrameStats>("render_stats", "what each frame did and cost")) {
  node_.mesh = DeclareRequiredParam<std::string>("mesh", "", "the real room's mesh");
  node_.summary =
      DeclareParam("summary", node_.summary, "", "JSON summary written at the end ('' = none)");
  node_.start_seq = DeclareParam("start_seq", node_.start_seq, "",
                                 "frames with a smaller sequence number pass through");
  DeclareRenderParams();
  // Declared first: at equal stamps a placement is taken before the frame it applies to.
  DeclareInput<msgs::VirtualScene>(
      "scene",
      [this](const auto& s) {
        scene_ = s;
        if (renderer_) renderer_->Place(s->objects);
      },
      "virtual objects to insert");
  // Before the frames: at equal stamps a frame's gain is known when the frame is.
  DeclareInput<msgs::LearningStats>(
      "stats",
      [this](const std::shared_ptr<const msgs::LearningStats>& s) {
        if (!s->learned) return;
        const Eigen::Vector3f g =
            (s->exposure_relative * Eigen::Vector3d(s->gain_rgb[0], s->gain_rgb[1], s->gain_rgb[2]))
                .cast<float>();
        if (g.allFinite() && (g.array() > 0).all()) {
          gains_.emplace_back(s->header.stamp_ns, g);
          if (gains_.size() > kKeptGains) gains_.pop_front();
        }
      },
      "the learner's statistics: the gain each frame's camera had (unpublished: "
      "the field's own scale)",
      graph::QueuePolicy::KeepLast(8))
      .Optional();
  DeclareInput<msgs::RgbdFrame>(
      "frame",
      [this](const auto& f) {
        if (auto p = pairer_.AddA(f)) {
          pending_.push_back(*p);
          Drain(false);
        }
      },
      "camera frames, I_B");
  DeclareInput<msgs::PoseStamped>(
      "pose",
      [this](const auto& pose) {
        if (auto p = pairer_.AddB(pose)) {
          pending_.push_back(*p);
          Drain(false);
        }
      },
      "camera pose per frame");
  DeclareInput<msgs::IlluminationSnapshot>(
      "snapshot",
      [this](const auto& s) {
        if (s->field) field_ = s->field;
        if (s->emitters) emitters_ = s->emitters;
        snapshot_stamp_ns_ = s->header.stamp_ns;
        any_snapshot_ = true;
        Drain(false);
      },
      "learned radiance");
}

void ArRendererNode::DeclareRenderParams() {
  render::ArRendererParams& p = params_;
  auto& r = p.render;
  r.spp = DeclareParam("spp", r.spp, "", "primary rays per pixel");
  r.max_depth = DeclareParam("max_depth", r.max_depth, "", "bounces after the primary hit");
  r.seed = static_cast<uint64_t>(
      DeclareParam("seed", static_cast<int64_t>(r.seed), "", "random stream"));
  p.denoise = DeclareParam("denoise", p.denoise, "", "a-trous filter the added image");
  p.temporal = DeclareParam("temporal", p.temporal, "", "temporal reprojection");
  p.atrous.iterations =
      DeclareParam("atrous_iterations", p.atrous.iterations, "", "a-trous passes");
  p.local_margin =
      DeclareParam("local_margin", p.local_margin, "", "Omega_L = objects' box scaled by 1 + this");
  p.hdr = DeclareParam("hdr", p.hdr, "", "fit alpha_loss where models saturate");
  p.fit.tau_max = static_cast<float>(DeclareParam("tau_max", static_cast<double>(p.fit.tau_max), "",
                                                  "saturation level of a model's intercept"));
  p.fit.n_t = DeclareParam("n_t", p.fit.n_t, "", "irradiance rays per fitted pixel");
  p.fit.max_pixels = DeclareParam("fit_pixels", p.fit.max_pixels, "", "local pixels in the fit");
  std::vector<double> fitted;  // ArRendererParams::rho_fixed is empty: fit rho
  if (p.rho_fixed) fitted = {p.rho_fixed->x(), p.rho_fixed->y(), p.rho_fixed->z()};
  const auto rho = DeclareParam("rho", fitted, "", "local reflectance [r, g, b]; [] = fitted");
  const auto distant = DeclareParam("distant", std::string(render::ToString(p.distant)), "",
                                    "what paths see in Omega_D: 'field' or 'environment_map'");
  const auto envmap_at = DeclareParam("envmap_at", std::string(render::ToString(p.envmap_centre)),
                                      "", "the map's capture point: 'room_centre' or 'objects'");
  p.envmap_width = DeclareParam("envmap_width", p.envmap_width, "texels", "the map's width");
  if (r.spp < 1) ThrowParamError("spp", "must be >= 1");
  if (r.max_depth < 1) ThrowParamError("max_depth", "must be >= 1");
  if (p.atrous.iterations < 0) ThrowParamError("atrous_iterations", "must be >= 0");
  if (!(p.local_margin >= 0)) ThrowParamError("local_margin", "must be >= 0");
  if (!(p.fit.tau_max > 0 && p.fit.tau_max <= 1)) ThrowParamError("tau_max", "must be in (0, 1]");
  if (p.fit.n_t < 16) ThrowParamError("n_t", "must be >= 16");
  if (p.fit.max_pixels < 1) ThrowParamError("fit_pixels", "must be >= 1");
  if (p.envmap_width < 8) ThrowParamError("envmap_width", "must be >= 8");
  if (!rho.empty()) {
    if (rho.size() != 3 || *std::min_element(rho.begin(), rho.end()) < 0 ||
        *std::max_element(rho.begin(), rho.end()) > 1) {
      ThrowParamError("rho", "must be [] or [r, g, b] in [0, 1]");
    }
    p.rho_fixed = Eigen::Vector3f(static_cast<float>(rho[0]), static_cast<float>(rho[1]),
                                  static_cast<float>(rho[2]));
  }
  if (!render::Parse(distant, &p.distant)) {
    ThrowParamError("distant", "must be 'field' or 'environment_map', got '" + distant + "'");
  }
  if (!render::Parse(envmap_at, &p.envmap_centre)) {
    ThrowParamError("envmap_at", "must be 'room_centre' or 'objects', got '" + envmap_at + "'");
  }
}

void ArRendererNode::Start() {
  auto room = std::make_shared<const core::TriangleMesh>(geometry::LoadMesh(node_.mesh));
  renderer_ = std::make_unique<render::ArRenderer>(room, params_);
  if (scene_) renderer_->Place(scene_->objects);
}

void ArRendererNode::PrepareOnce(const Pair& p) {
  const auto& [frame, pose] = p;
  if (prepare_ms_ || !renderer_->scene()->has_virtual() || !frame->calibration ||
      pose->status != msgs::TrackingStatus::kOk) {
    return;
  }
  try {
    prepare_ms_ = renderer_->Prepare(*frame->calibration, frame->color_bgr8.cols,
                                     frame->color_bgr8.rows, pose->world_from_camera);
  } catch (const std::invalid_argument&) {
    // A frame unlike its calibration: Render says so if it is ever rendered (one passed through
    // is not an error); a later frame prepares.
  }
}

void ArRendererNode::Drain(bool all) {
  // Frames that wait for their snapshot take the first frame's setup off the render.
  if (!pending_.empty()) PrepareOnce(pending_.front());
  while (!pending_.empty()) {
    const int64_t stamp = pending_.front().first->header.stamp_ns;
    // In lockstep the snapshot of this very frame is on its way: wait for it. A backlog (a slow
    // learner in realtime) is rendered with the newest field there is.
    const bool ready = any_snapshot_ && snapshot_stamp_ns_ >= stamp;
    if (!ready && !all && pending_.size() <= 4) return;
    Process(pending_.front());
    pending_.pop_front();
  }
}

msgs::ArFrameStats ArRendererNode::Stats(const msgs::Header& header,
                                         const render::ArFrame& f) const {
  msgs::ArFrameStats s;
  s.header = header;
  s.traced = f.traced;
  s.fitted = f.fitted;
  s.spp = params_.render.spp;
  s.denoise = params_.denoise;
  s.render_ms = f.render_ms;
  s.denoise_ms = f.denoise_ms;
  s.fit_ms = f.fit_ms;
  s.total_ms = f.total_ms;
  s.pixels = f.diff.stats.pixels;
  s.pixels_traced = f.diff.stats.pixels_traced;
  s.rays = f.diff.stats.rays;
  s.missing_queries = f.diff.stats.missing_queries;
  s.specular_events = f.diff.stats.specular_events;
  s.shadow_rays = f.diff.stats.shadow_rays;
  if (f.traced) s.gain_rgb = renderer_->frame_gain();
  if (const render::EmitterSampler* e = renderer_->emitters()) s.emitters = e->shared_set();
  if (const render::EnvironmentMap* env = renderer_->environment_map()) {
    s.distant_bytes = env->MemoryBytes();
  }
  if (const auto& fit = renderer_->fit()) {
    s.has_fit = true;
    s.fit = {fit->rho,          fit->alpha_loss, fit->alpha_identified, fit->saturated_models,
             fit->observations, fit->ms};
  }
  return s;
}

Eigen::Vector3f ArRendererNode::GainAt(int64_t stamp_ns) const {
  // The frame's own, else the last one before it (an exposure moves a step per frame), else the
  // first there is.
  for (auto it = gains_.rbegin(); it != gains_.rend(); ++it) {
    if (it->first <= stamp_ns) return it->second;
  }
  return gains_.empty() ? Eigen::Vector3f::Ones() : gains_.front().second;
}

void ArRendererNode::Process(const Pair& p) {
  const auto& [frame, pose] = p;
  msgs::ImageMsg img, mM, ma;
  img.header = mM.header = ma.header = frame->header;
  img.name = "ar";
  img.encoding = msgs::ImageEncoding::kBgr8;
  mM.name = "mask_M";
  ma.name = "mask_a";
  mM.encoding = ma.encoding = msgs::ImageEncoding::kMono32F;
  const bool render = frame->calibration && pose->status == msgs::TrackingStatus::kOk &&
                      static_cast<int64_t>(frame->header.seq) >= node_.start_seq && field_;
  render::ArFrame f;
  if (render) {
    renderer_->SetEmitters(emitters_);
    renderer_->SetFrameGain(GainAt(frame->header.stamp_ns));
    f = renderer_->Render(frame->color_bgr8, *frame->calibration, pose->world_from_camera, field_,
                          frame->header.seq);
    if (f.fitted) {
      const auto& fit = *renderer_->fit();
      std::cerr << "relume: " << Context() << ": fitted rho = (" << fit.rho.transpose()
                << "), alpha_loss = " << fit.alpha_loss
                << (fit.alpha_identified ? "" : " (not identified: no saturated model)") << " on "
                << fit.observations << " pixels in " << f.fit_ms << " ms\n";
    }
    img.image = f.composite_bgr8;
    if (f.traced) {
      mM.image = f.diff.M;
      ma.image = f.diff.a;
      render_ms_.push_back(f.render_ms);
      denoise_ms_.push_back(f.denoise_ms);
      total_ms_.push_back(f.total_ms);
      traced_pixels_ += f.diff.stats.pixels_traced;
      const Eigen::Vector3f& g = renderer_->frame_gain();
      frame_gains_.push_back({static_cast<double>(frame->header.seq), g.x(), g.y(), g.z()});
      pixels_ += f.diff.stats.pixels;
      specular_events_ += f.diff.stats.specular_events;
    }
  } else {
    img.image = frame->color_bgr8;
    ++passed_through_;
  }
  if (mM.image.empty()) {
    mM.image = cv::Mat(frame->color_bgr8.size(), CV_32FC1, cv::Scalar(0));
    ma.image = mM.image;
  }
  image_out_.Publish(std::move(img));
  mask_M_out_.Publish(std::move(mM));
  mask_a_out_.Publish(std::move(ma));
  stats_out_.Publish(Stats(frame->header, f));
}

void ArRendererNode::OnEndOfStream() {
  Drain(true);
  const double med = core::Percentile(total_ms_, 0.5), p90 = core::Percentile(total_ms_, 0.9);
  std::cerr << "relume: " << Context() << ": rendered " << total_ms_.size() << " AR frames ("
            << passed_through_ << " passed through), " << med << " ms median, " << p90
            << " ms p90; traced " << (pixels_ ? 100.0 * traced_pixels_ / pixels_ : 0.0)
            << "% of pixels\n";
  if (node_.summary.empty()) return;
  nlohmann::json j;
  j["frames_rendered"] = total_ms_.size();
  j["frames_passed_through"] = passed_through_;
  j["ms_per_frame_median"] = med;
  j["ms_per_frame_p90"] = p90;
  j["prepare_ms"] = prepare_ms_ ? *prepare_ms_ : 0.0;
  j["render_ms_median"] = core::Percentile(render_ms_, 0.5);
  j["denoise_ms_median"] = core::Percentile(denoise_ms_, 0.5);
  j["traced_pixel_fraction"] = pixels_ ? static_cast<double>(traced_pixels_) / pixels_ : 0.0;
  j["specular_events"] = specular_events_;
  j["spp"] = params_.render.spp;
  j["denoise"] = params_.denoise;
  j["objects"] = scene_ ? scene_->objects.size() : 0;
  j["frame_gains"] = frame_gains_;  // [seq, R, G, B] of each rendered frame
  if (renderer_ && renderer_->fit()) j["hdr"] = eval::HdrFitJson(*renderer_->fit());
  if (renderer_ && renderer_->emitters()) {
    j["emitters"] = eval::EmittersJson(renderer_->emitters()->set());
  }
  std::ofstream out(node_.summary);
  out << j.dump(2) << "\n";
  if (!out) throw std::runtime_error("cannot write summary '" + node_.summary + "'");
}

}  // namespace relume::nodes

RELUME_REGISTER_NODE(relume::nodes::ArRendererNode, "ar_renderer",
                     "Differential path tracing of virtual objects into camera frames")
