#include "nodes/estimate_scorer/estimate_scorer.h"

#include <algorithm>
#include <cmath>
#include <filesystem>

#include <opencv2/imgcodecs.hpp>

#include "lib/eval/reference_noise.h"
#include "lib/geometry/mesh_io.h"
#include "lib/graph/node_registry.h"
#include "lib/illum/voxel_volume.h"
#include "lib/io/calibration_io.h"
#include "lib/io/image_file.h"

namespace relume::nodes {
namespace {
namespace fs = std::filesystem;
}  // namespace

EstimateScorerNode::EstimateScorerNode(const graph::NodeConfig& config)
    : Node(config),
      section_out_(DeclareOutput<msgs::ReportSection>("section", "the report's estimate section")) {
  auto& p = params_;
  p.dataset = DeclareRequiredParam<std::string>(
      "dataset", "", "the sequence folder: eval/views.json and its ground truth");
  p.name = DeclareRequiredParam<std::string>("name", "", "the estimator's name in the report");
  p.role = DeclareParam("role", p.role, "", "'main' (the method) or 'baseline'");
  p.mesh = DeclareParam("mesh", p.mesh, "", "the room mesh; \"\" = <dataset>/mesh/scene.ply");
  p.calibration = DeclareParam("calibration", p.calibration, "",
                               "calibration file; \"\" = <dataset>/calib/camera.yaml");
  p.images = DeclareParam("images", p.images, "",
                          "folder for each view's estimate, truth and error images ('' = none)");
  p.series = DeclareParam("series", p.series, "",
                          "the learner family of an accuracy-against-memory curve ('' = none)");
  p.memory_budget_mb = DeclareParam("memory_budget_mb", p.memory_budget_mb, "MB",
                                    "the budget its learner ran under, for that curve");
  if (!(p.memory_budget_mb >= 0) || !std::isfinite(p.memory_budget_mb)) {
    ThrowParamError("memory_budget_mb", "must be finite and >= 0");
  }
  if (p.role != "main" && p.role != "baseline") {
    ThrowParamError("role", "must be 'main' or 'baseline', got '" + p.role + "'");
  }
  run_.name = p.name;
  run_.role = p.role;
  run_.series = p.series;
  run_.memory_budget_mb = p.memory_budget_mb;
  // Stats first: at equal stamps a frame's cost is counted before its field is scored.
  DeclareInput<msgs::LearningStats>(
      "stats", [this](const auto& s) { OnStats(*s); }, "per-frame learning statistics",
      graph::QueuePolicy::Blocking(8));
  DeclareInput<msgs::IlluminationSnapshot>(
      "snapshot",
      [this](const auto& s) {
        last_ = s->header;
        // The last field is often the one published with the last frame, sent again.
        if (s->field && !(scored_any_ && s->version == scored_version_)) {
          Score(*s->field);
          scored_any_ = true;
          scored_version_ = s->version;
        }
      },
      "fields to score", graph::QueuePolicy::Blocking(4));
}

void EstimateScorerNode::Start() {
  const fs::path root(params_.dataset);
  const std::string mesh =
      params_.mesh.empty() ? (root / "mesh" / "scene.ply").string() : params_.mesh;
  const std::string calib =
      params_.calibration.empty() ? (root / "calib" / "camera.yaml").string() : params_.calibration;
  const core::CameraCalibration c = io::LoadCalibration(calib);
  room_ = geometry::LoadMeshScene(mesh);
  rays_ = std::make_unique<geometry::PixelRayTable>(c.intrinsics);
  linearizer_ = std::make_unique<io::ColorLinearizer>(c);
  views_ = eval::LoadEvalViews(params_.dataset, {.truth = true}, c);
  for (const auto& v : views_) {
    run_.views.push_back(v.name);
    run_.reference_noise_psnr.push_back(
        eval::ReferenceNoisePsnr(eval::ReferenceNoiseSigma(v.truth_linear)));
  }
  if (!params_.images.empty()) fs::create_directories(params_.images);
}

void EstimateScorerNode::OnStats(const msgs::LearningStats& s) {
  last_ = s.header;
  ++run_.frames_total;
  models_ = s.models;
  bytes_ = s.model_bytes;
  run_.peak_bytes = std::max({run_.peak_bytes, static_cast<size_t>(s.model_bytes),
                              static_cast<size_t>(s.peak_model_bytes)});
  if (!s.learned) return;
  ++run_.frames_learned;
  const double ms = s.raycast_ms + s.learn_ms;
  run_.ms.push_back(ms);
  run_.raycast_ms.push_back(s.raycast_ms);
  run_.update_ms.push_back(s.learn_ms);
  if (s.feedback_ms > 0) run_.feedback_ms.push_back(s.feedback_ms);
  frame_gains_.push_back(
      {s.header.stamp_ns,
       s.exposure_relative * Eigen::Vector3d(s.gain_rgb[0], s.gain_rgb[1], s.gain_rgb[2]),
       s.world_from_camera, s.mean_depth_m});
  if (s.gain_rgb != std::array<double, 3>{1, 1, 1}) {
    run_.gains.push_back({static_cast<double>(s.header.seq), s.gain_rgb[0], s.gain_rgb[1],
                          s.gain_rgb[2], s.gain_estimated ? 1.0 : 0.0});
  }
  cumulative_ms_ += ms;
  eval::CurvePoint m;
  m.frames = run_.frames_learned;
  m.models = models_;
  m.bytes = bytes_;
  run_.memory.push_back(m);
}

void EstimateScorerNode::Score(const core::RadianceField& field) {
  eval::CurvePoint p;
  p.frames = run_.frames_learned;
  p.cumulative_s = cumulative_ms_ / 1000;
  p.models = models_;
  p.bytes = bytes_;
  run_.final_scores.clear();
  run_.view_gain_rgb.clear();
  last_estimates_.clear();
  double psnr_sum = 0, coverage_sum = 0;
  size_t covered = 0;
  for (const eval::EvalView& v : views_) {
    cv::Mat est = eval::RenderEstimate(*room_, *rays_, v.world_from_camera, field);
    const eval::ViewGain g = eval::PredictViewGain(frame_gains_, v.stamp_ns, v.world_from_camera);
    if (g.gain_rgb != Eigen::Vector3d::Ones()) {
      cv::multiply(est, cv::Scalar(g.gain_rgb.z(), g.gain_rgb.y(), g.gain_rgb.x()), est);
    }
    run_.view_gain_rgb.push_back({g.gain_rgb.x(), g.gain_rgb.y(), g.gain_rgb.z()});
    run_.view_gain_from = eval::ToString(g.source);
    const eval::EstimateScore s = eval::ScoreEstimate(est, v.truth_linear);
    run_.final_scores.push_back(s);
    coverage_sum += s.coverage;
    if (std::isfinite(s.psnr)) {
      psnr_sum += s.psnr;
      ++covered;
    }
    if (!params_.images.empty()) last_estimates_.push_back(std::move(est));
  }
  p.psnr_mean = covered ? psnr_sum / covered : NAN;
  p.coverage_mean = views_.empty() ? 0 : coverage_sum / views_.size();
  run_.curve.push_back(p);
  if (const auto* vox = dynamic_cast<const illum::VoxelVolume*>(&field)) {
    run_.voxel_m = vox->voxel_m();
  }
}

void EstimateScorerNode::WriteImages() const {
  const fs::path out(params_.images);
  for (size_t k = 0; k < last_estimates_.size(); ++k) {
    const eval::EvalView& v = views_[k];
    const cv::Mat& est = last_estimates_[k];
    io::WriteImage((out / (v.name + "_estimate.exr")).string(), est);
    auto display = [&](const cv::Mat& linear) {
      cv::Mat clean = linear.clone();
      cv::patchNaNs(clean, 0.0);
      return linearizer_->Encode(clean);
    };
    const auto write = [&](const std::string& file, const cv::Mat& image) {
      if (!cv::imwrite((out / file).string(), image)) {
        throw std::runtime_error((out / file).string() + ": cannot write the image");
      }
    };
    write(v.name + "_estimate.png", display(est));
    write(v.name + "_truth.png", display(v.truth_linear));
    write(v.name + "_error.png", eval::ErrorHeatMap(est, v.truth_linear, 0.1));
  }
}

void EstimateScorerNode::OnEndOfStream() {
  if (run_.final_scores.empty()) {
    throw std::runtime_error("no field to score: the estimator published none");
  }
  run_.models = models_;
  run_.bytes = bytes_;
  WriteImages();
  msgs::ReportSection section;
  section.header = last_;
  section.body = eval::ToSection(run_);
  section_out_.Publish(std::move(section));
}

}  // namespace relume::nodes

RELUME_REGISTER_NODE(relume::nodes::EstimateScorerNode, "estimate_scorer",
                     "Scores an estimator's fields against held-out views: a report section")
