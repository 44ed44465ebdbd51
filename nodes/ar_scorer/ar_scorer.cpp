#include "nodes/ar_scorer/ar_scorer.h"

#include <filesystem>

#include <opencv2/imgcodecs.hpp>

#include "lib/graph/node_registry.h"
#include "lib/io/calibration_io.h"

namespace relume::nodes {
namespace {

namespace fs = std::filesystem;

std::string Fill(std::string pattern, const std::string& view) {
  const std::string key = "{view}";
  for (size_t at = pattern.find(key); at != std::string::npos; at = pattern.find(key, at)) {
    pattern.replace(at, key.size(), view);
    at += view.size();
  }
  return pattern;
}

void Write(const std::string& path, const cv::Mat& image) {
  if (path.empty()) return;
  const fs::path dir = fs::path(path).parent_path();
  if (!dir.empty()) fs::create_directories(dir);
  if (!cv::imwrite(path, image)) throw std::runtime_error(path + ": cannot write the image");
}

}  // namespace

ArScorerNode::ArScorerNode(const graph::NodeConfig& config)
    : Node(config),
      section_out_(DeclareOutput<msgs::ReportSection>("section", "the report's AR section")) {
  auto& p = params_;
  p.dataset = DeclareRequiredParam<std::string>(
      "dataset", "", "the sequence folder: eval/views.json and its AR references");
  p.name = DeclareRequiredParam<std::string>("name", "", "the renderer's name in the report");
  p.role = DeclareParam("role", p.role, "",
                        "'main', 'baseline' or 'sweep' (a point of error against time)");
  p.source = DeclareParam("source", p.source, "",
                          "'image' (ImageMsg + ArFrameStats) or 'frame' (RgbdFrame)");
  p.calibration = DeclareParam("calibration", p.calibration, "",
                               "calibration file; \"\" = <dataset>/calib/camera.yaml");
  p.write = DeclareParam("write", p.write, "",
                         "where to save each frame; {view} is the view's name ('' = nowhere)");
  p.write_reference = DeclareParam("write_reference", p.write_reference, "",
                                   "where to save each view's reference, the same way");
  p.note = DeclareParam("note", p.note, "",
                        "a remark for the report, e.g. where an environment map was captured");
  if (p.role != "main" && p.role != "baseline" && p.role != "sweep") {
    ThrowParamError("role", "must be 'main', 'baseline' or 'sweep', got '" + p.role + "'");
  }
  run_.name = p.name;
  run_.role = p.role;
  run_.note = p.note;
  if (p.source == "image") {
    // Stats first: at equal stamps a frame's cost is known before its image is scored.
    DeclareInput<msgs::ArFrameStats>(
        "stats", [this](const auto& s) { OnStats(*s); }, "what each frame cost",
        graph::QueuePolicy::Blocking(8));
    DeclareInput<msgs::ImageMsg>(
        "image",
        [this](const auto& m) {
          if (m->image.type() != CV_8UC3) {
            throw std::runtime_error("image seq " + std::to_string(m->header.seq) +
                                     ": expected a CV_8UC3 AR frame");
          }
          Score(m->header, m->image);
        },
        "the AR frames");
  } else if (p.source == "frame") {
    DeclareInput<msgs::RgbdFrame>(
        "frame", [this](const auto& f) { Score(f->header, f->color_bgr8); },
        "the views' backgrounds");
  } else {
    ThrowParamError("source", "must be 'image' or 'frame', got '" + p.source + "'");
  }
}

void ArScorerNode::Start() {
  const std::string calib = params_.calibration.empty()
                                ? (fs::path(params_.dataset) / "calib" / "camera.yaml").string()
                                : params_.calibration;
  const core::CameraCalibration c = io::LoadCalibration(calib);
  views_ = eval::LoadEvalViews(params_.dataset, {.real = true, .ar_reference = true}, c);
}

const eval::EvalView& ArScorerNode::ViewOf(const msgs::Header& h) const {
  if (h.seq >= views_.size()) {
    throw std::runtime_error("seq " + std::to_string(h.seq) + " is no view of " + params_.dataset +
                             " (it has " + std::to_string(views_.size()) + ")");
  }
  return views_[h.seq];
}

void ArScorerNode::OnStats(const msgs::ArFrameStats& s) {
  eval::ArViewResult& r = results_[s.header.seq];
  r.name = ViewOf(s.header).name;
  r.first = !seen_stats_;
  seen_stats_ = true;
  r.ms = s.total_ms - s.fit_ms;
  r.render_ms = s.render_ms;
  r.denoise_ms = s.denoise_ms;
  r.pixels_traced = s.pixels_traced;
  r.rays = s.rays;
  r.missing_queries = s.missing_queries;
  run_.spp = s.spp;
  run_.denoise = s.denoise;
  run_.bytes = std::max<size_t>(run_.bytes, s.distant_bytes);
  run_.shadow_rays += s.shadow_rays;
  if (s.emitters) run_.emitters = eval::EmittersJson(*s.emitters);
  if (s.has_fit) {
    render::HdrFitResult f;
    f.rho = s.fit.rho;
    f.alpha_loss = s.fit.alpha_loss;
    f.alpha_identified = s.fit.alpha_identified;
    f.saturated_models = s.fit.saturated_models;
    f.observations = s.fit.pixels;
    f.ms = s.fit.ms;
    run_.hdr = eval::HdrFitJson(f);
  }
}

void ArScorerNode::Score(const msgs::Header& h, const cv::Mat& bgr8) {
  const eval::EvalView& v = ViewOf(h);
  last_ = h;
  if (bgr8.size() != v.ar_bgr8.size()) {
    throw std::runtime_error("seq " + std::to_string(h.seq) + " (view " + v.name +
                             "): the frame's size differs from the reference's");
  }
  eval::ArViewResult& r = results_[h.seq];
  r.name = v.name;
  r.score = eval::ScoreAr(bgr8, v.ar_bgr8, v.real_bgr8);
  if (!params_.write.empty()) Write(Fill(params_.write, v.name), bgr8);
  if (!params_.write_reference.empty()) Write(Fill(params_.write_reference, v.name), v.ar_bgr8);
}

void ArScorerNode::OnEndOfStream() {
  if (results_.empty()) throw std::runtime_error("no frame to score");
  for (auto& [seq, r] : results_) run_.views.push_back(r);
  msgs::ReportSection section;
  section.header = last_;
  section.body = eval::ToSection(run_);
  section_out_.Publish(std::move(section));
}

}  // namespace relume::nodes

RELUME_REGISTER_NODE(relume::nodes::ArScorerNode, "ar_scorer",
                     "Scores AR frames of held-out views against their references: a section")
