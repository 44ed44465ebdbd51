#include "nodes/illumination_learner/illumination_learner.h"

#include <chrono>
#include <iostream>

#include "lib/core/param_error.h"
#include "lib/core/stats.h"
#include "lib/graph/node_registry.h"
#include "lib/illum/frame_gain.h"
#include "lib/illum/model_file.h"
#include "lib/illum/sample_batch_view.h"

namespace relume::nodes {

IlluminationLearnerNode::IlluminationLearnerNode(const graph::NodeConfig& config)
    : Node(config),
      snapshot_out_(DeclareOutput<msgs::IlluminationSnapshot>(
          "snapshot", "learned radiance; a field every snapshot_every learned frames")),
      last_out_(DeclareOutput<msgs::IlluminationSnapshot>(
          "last", "the last field alone, once the input has ended")),
      feedback_out_(
          DeclareOutput<msgs::ImageMsg>("feedback", "Eq. 4 estimate at this frame's pixels")),
      confidence_out_(DeclareOutput<msgs::ImageMsg>(
          "confidence", "confidence in [0, 1] at this frame's pixels; 0: scan here next")),
      stats_out_(DeclareOutput<msgs::LearningStats>("stats", "per-frame learning statistics")) {
  auto& p = params_;
  p.eps = DeclareParam("eps", p.eps, "", "neighbour weight threshold");
  p.search_radius_m =
      DeclareParam("search_radius_m", p.search_radius_m, "m", "neighbour search radius");
  p.rls.lambda_initial =
      DeclareParam("lambda_initial", p.rls.lambda_initial, "", "initial forgetting factor");
  p.rls.lambda_final =
      DeclareParam("lambda_final", p.rls.lambda_final, "", "final forgetting factor");
  p.rls.lambda_tau = DeclareParam("lambda_tau", p.rls.lambda_tau, "", "forgetting schedule rate");
  p.rls.p_initial = DeclareParam("p_initial", p.rls.p_initial, "", "initial P = p_initial I");
  p.rls.p_max = DeclareParam("p_max", p.rls.p_max, "", "eigenvalue bound on P");
  p.bandwidth.gamma2 = DeclareParam("gamma2", p.bandwidth.gamma2, "m^4",
                                    "Eq. 8 penalty on small b (the paper's 1e-10 in cm^4)");
  p.bandwidth.learning_rate =
      DeclareParam("learning_rate", p.bandwidth.learning_rate, "", "bandwidth SGD rate");
  p.bandwidth.adaptive = DeclareParam("adaptive_bandwidth", p.bandwidth.adaptive, "",
                                      "false: constant bandwidth (the paper's ablation)");
  p.initial_bandwidth_px = DeclareParam("initial_bandwidth_px", p.initial_bandwidth_px, "px",
                                        "initial b in pixel footprints");
  p.bandwidth.b_min = DeclareParam("b_min", p.bandwidth.b_min, "m", "smallest bandwidth");
  p.bandwidth.b_max = DeclareParam("b_max", p.bandwidth.b_max, "m", "largest bandwidth");
  p.gate.max_normal_angle_deg = DeclareParam("max_normal_angle_deg", p.gate.max_normal_angle_deg,
                                             "deg", "weight gate on normals");
  p.gate.plane_distance_bandwidths =
      DeclareParam("plane_distance_bandwidths", p.gate.plane_distance_bandwidths, "b",
                   "weight gate on the plane distance");
  p.tau_max = DeclareParam("tau_max", p.tau_max, "", "saturation threshold on intercepts");
  p.change_ratio = DeclareParam("change_ratio", p.change_ratio, "", "change detection; 0 = off");
  p.robust_k =
      DeclareParam("robust_k", p.robust_k, "", "Huber weight beyond this many RMS errors; 0 = off");
  p.memory_budget_mb = DeclareParam("memory_budget_mb", p.memory_budget_mb, "MB",
                                    "most memory the models may take; 0 = no limit");
  p.budget_widen =
      DeclareParam("budget_widen", p.budget_widen, "",
                   "new models this much wider each time the budget costs models that were not "
                   "redundant; 1 = off");
  auto& n = node_;
  n.feedback_every =
      DeclareParam("feedback_every", n.feedback_every, "frames", "feedback image rate; 0 = never");
  illum::FeedbackImageParams feedback;
  feedback.stride = DeclareParam("feedback_stride", feedback.stride, "px",
                                 "field asked at every n-th pixel of every n-th row, the pixels "
                                 "between blended from those on their surface (a multiple of the "
                                 "ray-caster's pixel_stride); 1 = every pixel");
  n.snapshot_every = DeclareParam("snapshot_every", n.snapshot_every, "frames",
                                  "a field every n learned frames; 0 = only after the last");
  n.feedback_in_frame_units =
      DeclareParam("feedback_in_frame_units", n.feedback_in_frame_units, "",
                   "the feedback at the frame's exposure (its fitted gain and reported "
                   "exposure), as the camera saw it; false: in the field's units");
  n.photometric_gain = DeclareParam("photometric_gain", n.photometric_gain, "",
                                    "fit a per-frame RGB gain to the field");
  n.load = DeclareParam("load", n.load, "", "model file to start from");
  n.save = DeclareParam("save", n.save, "", "model file to write at the end");
  if (n.feedback_every < 0) ThrowParamError("feedback_every", "must be >= 0");
  if (n.snapshot_every < 0) ThrowParamError("snapshot_every", "must be >= 0");
  if (feedback.stride < 1 || feedback.stride > 64)
    ThrowParamError("feedback_stride", "must be in [1, 64]");
  feedback_image_ = std::make_unique<illum::FeedbackImage>(feedback);
  DeclareInput<msgs::SurfaceSamples>(
      "samples", [this](const auto& s) { OnSamples(s); }, "surface samples",
      graph::QueuePolicy::Blocking(4));
  // The gain fit tells saturated models as the learner does.
  illum::FrameGainParams gain;
  gain.tau_max = params_.tau_max;
  gain_ = illum::FrameGainTracker(gain);
  try {
    learner_ = std::make_unique<illum::IlluminationLearner>(params_);
  } catch (const core::ParamError& e) {
    ThrowParamError(e.name(), e.complaint());
  }
}

void IlluminationLearnerNode::Start() {
  if (!node_.load.empty()) illum::LoadModels(node_.load, learner_.get());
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
  st.raycast_ms = s->raycast_ms;
  if (s->status == msgs::TrackingStatus::kOk && s->size() > 0) {
    const auto t0 = std::chrono::steady_clock::now();
    illum::SampleBatch batch = illum::BatchView(set);
    if (node_.photometric_gain && !set.exposure_fixed) {
      illum::FrameGain g;
      {
        // Dropped before the frame is learned: a field still held then makes the learner copy
        // what it changes.
        const auto field = learner_->models() > 0 ? learner_->Snapshot() : nullptr;
        g = gain_.Next(field.get(), batch, set.saturation_linear);
      }
      if (g.gain != Eigen::Vector3d::Ones()) {
        scaled_radiance_.resize(batch.count);
        illum::ApplyFrameGain(g, batch, scaled_radiance_.data());
        batch.radiance = scaled_radiance_.data();
      }
      st.gain_estimated = g.estimated;
      for (int c = 0; c < 3; ++c) st.gain_rgb[c] = g.gain[c];
    }
    last_gain_rgb_ = Eigen::Vector3d(st.gain_rgb[0], st.gain_rgb[1], st.gain_rgb[2]);
    const illum::LearnStats ls = learner_->LearnFrame(batch);
    st.learn_ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    total_ms_ += st.learn_ms;
    st.learned = true;
    st.exposure_relative = set.exposure_relative;
    st.world_from_camera = s->world_from_camera;
    st.mean_depth_m = core::MeanSampleDistanceM(set);
    st.created = ls.created;
    st.samples_used = ls.used;
    st.samples_rejected_nonfinite = ls.rejected_nonfinite;
    st.pairs = ls.pairs;
    st.pruned_redundant = ls.pruned_redundant;
    st.pruned_for_budget = ls.pruned_for_budget;
    st.orphans_over_budget = ls.orphans_over_budget;
    st.deferred_over_budget = ls.deferred_over_budget;
    pruned_redundant_ += ls.pruned_redundant;
    pruned_for_budget_ += ls.pruned_for_budget;
    orphans_over_budget_ += ls.orphans_over_budget;
    deferred_over_budget_ += ls.deferred_over_budget;
    ++frames_;
  } else {
    ++skipped_;
  }
  last_header_ = s->header;
  st.models = learner_->models();
  st.model_bytes = learner_->MemoryBytes();
  st.peak_model_bytes = learner_->PeakMemoryBytes();
  // A snapshot is cheap, but one still held when the next frame is learned makes the learner copy
  // what it changes: fields only as often as asked for.
  // Neither image is made for a graph where no node reads either (10 ms a frame on room_a).
  const bool feedback = node_.feedback_every > 0 && (s->header.seq % node_.feedback_every) == 0 &&
                        feedback_out_.subscribers() + confidence_out_.subscribers() > 0;
  const bool due = node_.snapshot_every > 0 && st.learned &&
                   frames_ % static_cast<uint64_t>(node_.snapshot_every) == 0;
  std::shared_ptr<const illum::IlluminationField> field;
  if (due || feedback) field = learner_->Snapshot();
  msgs::IlluminationSnapshot snap;
  snap.header = s->header;
  snap.version = learner_->version();
  if (due) snap.field = field;
  snapshot_out_.Publish(std::move(snap));
  if (feedback) {
    const Eigen::Vector3d gain = node_.feedback_in_frame_units
                                     ? Eigen::Vector3d(set.exposure_relative * last_gain_rgb_)
                                     : Eigen::Vector3d::Ones();
    st.feedback_ms = PublishFeedback(*s, *field, gain);
    feedback_ms_ += st.feedback_ms;
    feedback_each_ms_.push_back(st.feedback_ms);
    ++feedbacks_;
  }
  stats_out_.Publish(std::move(st));
}

double IlluminationLearnerNode::PublishFeedback(const msgs::SurfaceSamples& s,
                                                const illum::IlluminationField& field,
                                                const Eigen::Vector3d& gain_rgb) {
  const auto t0 = std::chrono::steady_clock::now();
  const core::SurfaceSampleSet& set = s.samples;
  auto unshared = [](const msgs::ImageMsg& m) { return msgs::PixelsUnshared(m.image); };
  const std::shared_ptr<msgs::ImageMsg> img_msg = feedback_pool_.Acquire(unshared);
  const std::shared_ptr<msgs::ImageMsg> conf_msg = confidence_pool_.Acquire(unshared);
  msgs::ImageMsg &img = *img_msg, &conf = *conf_msg;
  img.header = conf.header = s.header;
  img.name = "feedback";
  img.encoding = msgs::ImageEncoding::kBgrLinear32F;
  img.image.create(set.image_height, set.image_width, CV_32FC3);
  conf.name = "confidence";
  conf.encoding = msgs::ImageEncoding::kMono32F;
  conf.image.create(set.image_height, set.image_width, CV_32FC1);
  // create() makes continuous images: rows follow each other as Make writes them.
  feedback_image_->Make(field, set, img.image.ptr<float>(0), conf.image.ptr<float>(0),
                        gain_rgb.cast<float>());
  const double ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  feedback_out_.Publish(std::shared_ptr<const msgs::ImageMsg>(img_msg));
  confidence_out_.Publish(std::shared_ptr<const msgs::ImageMsg>(conf_msg));
  return ms;
}

void IlluminationLearnerNode::OnEndOfStream() {
  msgs::IlluminationSnapshot snap;
  snap.header = last_header_;
  snap.version = learner_->version();
  snap.field = learner_->Snapshot();
  snap.last = true;
  auto last = std::make_shared<const msgs::IlluminationSnapshot>(std::move(snap));
  snapshot_out_.Publish(last);
  last_out_.Publish(last);
  if (!node_.save.empty()) illum::SaveModels(*learner_, learner_->grid_cell_m(), node_.save);
  std::cerr << "relume: " << Context() << ": learned " << frames_ << " frames (" << skipped_
            << " skipped), " << learner_->models() << " models, " << learner_->MemoryBytes() / 1e6
            << " MB (records " << learner_->MemoryUse().records / 1e6 << ", index "
            << learner_->MemoryUse().index / 1e6 << ", keys " << learner_->MemoryUse().keys / 1e6
            << ", scratch " << learner_->MemoryUse().scratch / 1e6 << "; peak "
            << learner_->PeakMemoryBytes() / 1e6 << " MB), "
            << (frames_ ? total_ms_ / frames_ : 0.0) << " ms/frame mean, feedback "
            << (feedbacks_ ? feedback_ms_ / feedbacks_ : 0.0) << " ms mean, "
            << (feedbacks_ ? core::Median(feedback_each_ms_) : 0.0) << " ms median"
            << (params_.memory_budget_mb > 0
                    ? "; budget " + std::to_string(params_.memory_budget_mb) + " MB: removed " +
                          std::to_string(pruned_redundant_) + " redundant models and " +
                          std::to_string(pruned_for_budget_) + " more for room, " +
                          std::to_string(orphans_over_budget_) +
                          " samples waited for room to be modelled and " +
                          std::to_string(deferred_over_budget_) +
                          " for room in the frame's buffers; new models " +
                          std::to_string(learner_->creation_scale()) + "x wider"
                    : std::string())
            << (node_.save.empty() ? "" : ", saved to " + node_.save) << "\n";
}

}  // namespace relume::nodes

RELUME_REGISTER_NODE(
    relume::nodes::IlluminationLearnerNode, "illumination_learner",
    "Learns the room's radiance online: SurfaceSamples -> IlluminationSnapshot + feedback")
