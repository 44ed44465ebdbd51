#include "nodes/illumination_learner/illumination_learner.h"

#include <chrono>
#include <iostream>
#include <limits>

#include "lib/graph/node_registry.h"
#include "lib/illum/model_file.h"
#include "lib/illum/sample_batch_view.h"

namespace relume::nodes {

IlluminationLearnerNode::IlluminationLearnerNode(const graph::NodeConfig& config)
    : Node(config),
      snapshot_out_(
          DeclareOutput<msgs::IlluminationSnapshot>("snapshot", "learned radiance, per frame")),
      feedback_out_(
          DeclareOutput<msgs::ImageMsg>("feedback", "Eq. 4 estimate at this frame's pixels")),
      stats_out_(DeclareOutput<msgs::LearningStats>("stats", "per-frame learning statistics")) {
  auto& p = params_;
  p.eps = DeclareParam<double>("eps", p.eps, "", "neighbour weight threshold");
  p.search_radius_m =
      DeclareParam<double>("search_radius_m", p.search_radius_m, "m", "neighbour search radius");
  p.rls.lambda_initial =
      DeclareParam<double>("lambda_initial", p.rls.lambda_initial, "", "initial forgetting factor");
  p.rls.lambda_final =
      DeclareParam<double>("lambda_final", p.rls.lambda_final, "", "final forgetting factor");
  p.rls.lambda_tau =
      DeclareParam<double>("lambda_tau", p.rls.lambda_tau, "", "forgetting schedule rate");
  p.rls.p_initial =
      DeclareParam<double>("p_initial", p.rls.p_initial, "", "initial P = p_initial I");
  p.rls.p_max = DeclareParam<double>("p_max", p.rls.p_max, "", "eigenvalue bound on P");
  p.bandwidth.gamma2 =
      DeclareParam<double>("gamma2", p.bandwidth.gamma2, "m^4", "Eq. 8 penalty on small b");
  p.bandwidth.learning_rate =
      DeclareParam<double>("learning_rate", p.bandwidth.learning_rate, "", "bandwidth SGD rate");
  p.bandwidth.adaptive =
      DeclareParam<bool>("adaptive_bandwidth", true, "", "false: constant bandwidth (ablation)");
  p.initial_bandwidth_px = DeclareParam<double>("initial_bandwidth_px", p.initial_bandwidth_px,
                                                "px", "initial b in pixel footprints");
  p.bandwidth.b_min = DeclareParam<double>("b_min", p.bandwidth.b_min, "m", "smallest bandwidth");
  p.bandwidth.b_max = DeclareParam<double>("b_max", p.bandwidth.b_max, "m", "largest bandwidth");
  p.gate.max_normal_angle_deg = DeclareParam<double>(
      "max_normal_angle_deg", p.gate.max_normal_angle_deg, "deg", "weight gate on normals");
  p.gate.plane_distance_bandwidths =
      DeclareParam<double>("plane_distance_bandwidths", p.gate.plane_distance_bandwidths, "b",
                           "weight gate on the plane distance");
  p.tau_max = DeclareParam<double>("tau_max", p.tau_max, "", "saturation threshold on intercepts");
  p.change_ratio =
      DeclareParam<double>("change_ratio", p.change_ratio, "", "change detection; 0 = off");
  feedback_every_ =
      DeclareParam<int>("feedback_every", 1, "frames", "feedback image rate; 0 = never");
  load_path_ = DeclareParam<std::string>("load", "", "", "model file to start from");
  save_path_ = DeclareParam<std::string>("save", "", "", "model file to write at the end");
  if (feedback_every_ < 0) ThrowParamError("feedback_every", "must be >= 0");
  DeclareInput<msgs::SurfaceSamples>(
      "samples", [this](const auto& s) { OnSamples(s); }, "surface samples",
      graph::QueuePolicy::Blocking(4));
  try {
    learner_ = std::make_unique<illum::IlluminationLearner>(params_);
  } catch (const std::invalid_argument& e) {
    ThrowParamError("b_max", std::string("inconsistent learning parameters: ") + e.what());
  }
}

void IlluminationLearnerNode::Start() {
  if (!load_path_.empty()) illum::LoadModels(load_path_, learner_.get());
}

void IlluminationLearnerNode::OnSamples(const std::shared_ptr<const msgs::SurfaceSamples>& s) {
  // Samples may come from any node, not only the raycaster: a malformed message is an error that
  // says what is wrong, never an out-of-bounds read.
  const core::SurfaceSampleSet& set = s->samples;
  const size_t n = set.pixel_index.size();
  if (set.position_world.size() != n || set.normal_world.size() != n ||
      set.radiance_linear.size() != n || set.flags.size() != n) {
    throw std::runtime_error("SurfaceSamples seq " + std::to_string(s->header.seq) +
                             ": its arrays differ in length");
  }
  const uint64_t pixels = static_cast<uint64_t>(std::max(0, set.image_width)) *
                          static_cast<uint64_t>(std::max(0, set.image_height));
  for (uint32_t p : set.pixel_index) {
    if (p >= pixels) {
      throw std::runtime_error("SurfaceSamples seq " + std::to_string(s->header.seq) +
                               ": pixel index " + std::to_string(p) + " outside its " +
                               std::to_string(set.image_width) + "x" +
                               std::to_string(set.image_height) + " image");
    }
  }
  msgs::LearningStats st;
  st.header = s->header;
  if (s->status == msgs::TrackingStatus::kOk && s->size() > 0) {
    const auto t0 = std::chrono::steady_clock::now();
    const illum::LearnStats ls = learner_->LearnFrame(illum::BatchView(set));
    st.learn_ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    total_ms_ += st.learn_ms;
    st.created = ls.created;
    st.samples_used = ls.used;
    st.samples_rejected_nonfinite = ls.rejected_nonfinite;
    st.pairs = ls.pairs;
    ++frames_;
  } else {
    ++skipped_;
  }
  auto field = learner_->Snapshot();
  st.models = learner_->models();
  st.model_bytes = learner_->MemoryBytes();
  msgs::IlluminationSnapshot snap;
  snap.header = s->header;
  snap.version = field->version();
  snap.field = field;
  snapshot_out_.Publish(std::move(snap));
  if (feedback_every_ > 0 && (s->header.seq % feedback_every_) == 0) {
    msgs::ImageMsg img;
    img.header = s->header;
    img.name = "feedback";
    img.encoding = msgs::ImageEncoding::kBgrLinear32F;
    img.image = cv::Mat(set.image_height, set.image_width, CV_32FC3,
                        cv::Scalar::all(std::numeric_limits<float>::quiet_NaN()));
    std::vector<Eigen::Vector3f> L(s->size());
    field->QueryBatch(set.position_world.data(), set.normal_world.data(), set.size(), L.data());
    auto* px = img.image.ptr<cv::Vec3f>(0);
    for (size_t i = 0; i < s->size(); ++i) {
      if (set.flags[i] & core::kSampleRejectMask) continue;
      px[set.pixel_index[i]] = cv::Vec3f(L[i].z(), L[i].y(), L[i].x());
    }
    feedback_out_.Publish(std::move(img));
  }
  stats_out_.Publish(std::move(st));
}

void IlluminationLearnerNode::OnEndOfStream() {
  if (!save_path_.empty()) illum::SaveModels(*learner_, learner_->grid_cell_m(), save_path_);
  std::cerr << "relume: " << Context() << ": learned " << frames_ << " frames (" << skipped_
            << " skipped), " << learner_->models() << " models, " << learner_->MemoryBytes() / 1e6
            << " MB, " << (frames_ ? total_ms_ / frames_ : 0.0) << " ms/frame mean"
            << (save_path_.empty() ? "" : ", saved to " + save_path_) << "\n";
}

}  // namespace relume::nodes

RELUME_REGISTER_NODE(
    relume::nodes::IlluminationLearnerNode, "illumination_learner",
    "Learns the room's radiance online: SurfaceSamples -> IlluminationSnapshot + feedback")
