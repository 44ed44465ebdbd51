#include "nodes/ar_renderer/ar_renderer.h"

#include <algorithm>
#include <fstream>
#include <iostream>

#include <nlohmann/json.hpp>

#include "lib/geometry/mesh_io.h"
#include "lib/graph/node_registry.h"

namespace relume::nodes {
namespace {

double Percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  return v[static_cast<size_t>(q * static_cast<double>(v.size() - 1) + 0.5)];
}

}  // namespace

ArRendererNode::ArRendererNode(const graph::NodeConfig& config)
    : Node(config),
      mesh_path_(DeclareRequiredParam<std::string>("mesh", "", "the real room's mesh")),
      summary_path_(DeclareParam<std::string>("summary", "", "",
                                              "JSON summary written at the end ('' = none)")),
      start_seq_(static_cast<uint64_t>(DeclareParam<int64_t>(
          "start_seq", 0, "", "frames with a smaller sequence number pass through"))),
      image_out_(DeclareOutput<msgs::ImageMsg>("image", "the AR frame, camera codes")),
      mask_M_out_(DeclareOutput<msgs::ImageMsg>("mask_M", "virtual object coverage M")),
      mask_a_out_(DeclareOutput<msgs::ImageMsg>("mask_a", "local region coverage a")) {
  auto& r = params_.render;
  r.spp = DeclareParam<int>("spp", 2, "", "primary rays per pixel");
  r.max_depth = DeclareParam<int>("max_depth", 4, "", "bounces after the primary hit");
  r.seed = static_cast<uint64_t>(DeclareParam<int64_t>("seed", 1, "", "random stream"));
  params_.denoise = DeclareParam<bool>("denoise", true, "", "a-trous filter the added image");
  params_.temporal = DeclareParam<bool>("temporal", true, "", "temporal reprojection");
  params_.atrous.iterations = DeclareParam<int>("atrous_iterations", 5, "", "a-trous passes");
  params_.local_margin =
      DeclareParam<double>("local_margin", 0.1, "", "Omega_L = objects' box scaled by 1 + this");
  params_.hdr = DeclareParam<bool>("hdr", true, "", "fit alpha_loss where models saturate");
  params_.fit.tau_max = static_cast<float>(
      DeclareParam<double>("tau_max", 0.95, "", "saturation level of a model's intercept"));
  params_.fit.n_t = DeclareParam<int>("n_t", 2048, "", "irradiance rays per fitted pixel");
  params_.fit.max_pixels = DeclareParam<int>("fit_pixels", 256, "", "local pixels in the fit");
  const auto rho =
      DeclareParam<std::vector<double>>("rho", {}, "", "local reflectance [r, g, b]; [] = fitted");
  if (r.spp < 1) ThrowParamError("spp", "must be >= 1");
  if (r.max_depth < 1) ThrowParamError("max_depth", "must be >= 1");
  if (params_.atrous.iterations < 0) ThrowParamError("atrous_iterations", "must be >= 0");
  if (!(params_.local_margin >= 0)) ThrowParamError("local_margin", "must be >= 0");
  if (!(params_.fit.tau_max > 0 && params_.fit.tau_max <= 1)) {
    ThrowParamError("tau_max", "must be in (0, 1]");
  }
  if (params_.fit.n_t < 16) ThrowParamError("n_t", "must be >= 16");
  if (params_.fit.max_pixels < 1) ThrowParamError("fit_pixels", "must be >= 1");
  if (!rho.empty()) {
    if (rho.size() != 3 || *std::min_element(rho.begin(), rho.end()) < 0 ||
        *std::max_element(rho.begin(), rho.end()) > 1) {
      ThrowParamError("rho", "must be [] or [r, g, b] in [0, 1]");
    }
    params_.rho_fixed = Eigen::Vector3f(static_cast<float>(rho[0]), static_cast<float>(rho[1]),
                                        static_cast<float>(rho[2]));
  }
  // Declared first: at equal stamps a placement is taken before the frame it applies to.
  DeclareInput<msgs::VirtualScene>(
      "scene",
      [this](const auto& s) {
        scene_ = s;
        if (renderer_) renderer_->Place(s->objects);
      },
      "virtual objects to insert");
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
        snapshot_ = s;
        Drain(false);
      },
      "learned radiance");
}

void ArRendererNode::Start() {
  auto room = std::make_shared<const core::TriangleMesh>(geometry::LoadMesh(mesh_path_));
  renderer_ = std::make_unique<render::ArRenderer>(room, params_);
  if (scene_) renderer_->Place(scene_->objects);
}

void ArRendererNode::Drain(bool all) {
  while (!pending_.empty()) {
    const int64_t stamp = pending_.front().first->header.stamp_ns;
    // In lockstep the snapshot of this very frame is on its way: wait for it. A backlog (a slow
    // learner in realtime) is rendered with the newest snapshot there is.
    const bool ready = snapshot_ && snapshot_->header.stamp_ns >= stamp;
    if (!ready && !all && pending_.size() <= 4) return;
    Process(pending_.front());
    pending_.pop_front();
  }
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
                      frame->header.seq >= start_seq_ && snapshot_ && snapshot_->field;
  if (render) {
    render::ArFrame f =
        renderer_->Render(frame->color_bgr8, *frame->calibration, pose->world_from_camera,
                          snapshot_->field, frame->header.seq);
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
}

void ArRendererNode::OnEndOfStream() {
  Drain(true);
  const double med = Percentile(total_ms_, 0.5), p90 = Percentile(total_ms_, 0.9);
  std::cerr << "relume: " << Context() << ": rendered " << total_ms_.size() << " AR frames ("
            << passed_through_ << " passed through), " << med << " ms median, " << p90
            << " ms p90; traced " << (pixels_ ? 100.0 * traced_pixels_ / pixels_ : 0.0)
            << "% of pixels\n";
  if (summary_path_.empty()) return;
  nlohmann::json j;
  j["frames_rendered"] = total_ms_.size();
  j["frames_passed_through"] = passed_through_;
  j["ms_per_frame_median"] = med;
  j["ms_per_frame_p90"] = p90;
  j["render_ms_median"] = Percentile(render_ms_, 0.5);
  j["denoise_ms_median"] = Percentile(denoise_ms_, 0.5);
  j["traced_pixel_fraction"] = pixels_ ? static_cast<double>(traced_pixels_) / pixels_ : 0.0;
  j["specular_events"] = specular_events_;
  j["spp"] = params_.render.spp;
  j["denoise"] = params_.denoise;
  j["objects"] = scene_ ? scene_->objects.size() : 0;
  if (renderer_ && renderer_->fit()) {
    const auto& f = *renderer_->fit();
    j["hdr"] = {{"rho", {f.rho.x(), f.rho.y(), f.rho.z()}},
                {"alpha_loss", f.alpha_loss},
                {"alpha_identified", f.alpha_identified},
                {"saturated_models", f.saturated_models},
                {"pixels", f.observations},
                {"ms", f.ms}};
  }
  std::ofstream out(summary_path_);
  if (!out) throw std::runtime_error("cannot write summary '" + summary_path_ + "'");
  out << j.dump(2) << "\n";
}

}  // namespace relume::nodes

RELUME_REGISTER_NODE(relume::nodes::ArRendererNode, "ar_renderer",
                     "Differential path tracing of virtual objects into camera frames")
