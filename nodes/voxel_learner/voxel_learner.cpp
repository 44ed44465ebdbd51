#include "nodes/voxel_learner/voxel_learner.h"

#include <chrono>

#include "lib/core/param_error.h"
#include "lib/graph/node_registry.h"

namespace relume::nodes {

VoxelLearnerNode::VoxelLearnerNode(const graph::NodeConfig& config)
    : Node(config),
      snapshot_out_(DeclareOutput<msgs::IlluminationSnapshot>(
          "snapshot", "the volume; a copy every snapshot_every learned frames")),
      last_out_(DeclareOutput<msgs::IlluminationSnapshot>(
          "last", "the volume alone, once the input has ended")),
      stats_out_(DeclareOutput<msgs::LearningStats>("stats", "per-frame statistics")) {
  params_.voxel_m = DeclareParam("voxel_m", params_.voxel_m, "m", "voxel edge");
  params_.snapshot_every = DeclareParam("snapshot_every", params_.snapshot_every, "frames",
                                        "a copy every n learned frames; 0 = only after the last");
  if (params_.snapshot_every < 0) ThrowParamError("snapshot_every", "must be >= 0");
  try {
    volume_ = std::make_unique<illum::VoxelVolume>(params_.voxel_m);
  } catch (const core::ParamError& e) {
    ThrowParamError(e.name(), e.complaint());
  }
  DeclareInput<msgs::SurfaceSamples>(
      "samples", [this](const auto& s) { OnSamples(s); }, "surface samples",
      graph::QueuePolicy::Blocking(4));
}

void VoxelLearnerNode::OnSamples(const std::shared_ptr<const msgs::SurfaceSamples>& s) {
  msgs::LearningStats st;
  st.header = last_header_ = s->header;
  st.raycast_ms = s->raycast_ms;
  if (s->status == msgs::TrackingStatus::kOk && s->size() > 0) {
    const auto t0 = std::chrono::steady_clock::now();
    volume_->AddSamples(s->samples);
    st.learn_ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    st.learned = true;
    st.samples_used = s->samples.counts.used;
    st.exposure_relative = s->samples.exposure_relative;
    st.world_from_camera = s->world_from_camera;
    st.mean_depth_m = core::MeanSampleDistanceM(s->samples);
    ++frames_;
  }
  st.models = volume_->voxels();
  st.model_bytes = volume_->MemoryBytes();
  msgs::IlluminationSnapshot snap;
  snap.header = s->header;
  snap.version = frames_;
  if (params_.snapshot_every > 0 && st.learned &&
      frames_ % static_cast<uint64_t>(params_.snapshot_every) == 0) {
    snap.field = std::make_shared<const illum::VoxelVolume>(*volume_);
  }
  snapshot_out_.Publish(std::move(snap));
  stats_out_.Publish(std::move(st));
}

void VoxelLearnerNode::OnEndOfStream() {
  msgs::IlluminationSnapshot snap;
  snap.last = true;
  snap.header = last_header_;
  snap.version = frames_;
  snap.field = std::shared_ptr<const illum::VoxelVolume>(std::move(volume_));
  auto last = std::make_shared<const msgs::IlluminationSnapshot>(std::move(snap));
  snapshot_out_.Publish(last);
  last_out_.Publish(last);
}

}  // namespace relume::nodes

RELUME_REGISTER_NODE(relume::nodes::VoxelLearnerNode, "voxel_learner",
                     "The voxel-average baseline: SurfaceSamples -> IlluminationSnapshot + stats")
