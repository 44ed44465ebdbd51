#pragma once
// voxel_learner: the paper's baseline estimator, a sparse volume of voxel-average radiance
// (lib/illum/voxel_volume.h), fed the same samples as the illumination learner and publishing
// the same streams, so that it can stand in for it anywhere in a graph.
//
//   inputs:
//     samples : SurfaceSamples  [blocking(4)]  frames with status != ok are skipped
//   outputs:
//     snapshot : IlluminationSnapshot  one per input frame, a copy of the volume every
//                                      snapshot_every learned frames (the others null); then the
//                                      volume itself, marked last
//     last : IlluminationSnapshot  the volume alone, once, after the input has ended
//     stats : LearningStats  one per input frame, with its pose, depth and reported exposure
//   parameters:
//     voxel_m : double = 0.01 [m]  voxel edge
//     snapshot_every : int = 0 [frames]  a copy every n learned frames; 0 = only after the last

#include <memory>

#include "lib/graph/node.h"
#include "lib/illum/voxel_volume.h"
#include "msgs/illumination_snapshot.h"
#include "msgs/learning_stats.h"
#include "msgs/surface_samples.h"

namespace relume::nodes {

struct VoxelLearnerNodeParams {
  double voxel_m = 0.01;
  // Copies cost the whole volume, so by default there is only the last.
  int snapshot_every = 0;
};

class VoxelLearnerNode : public graph::Node {
 public:
  explicit VoxelLearnerNode(const graph::NodeConfig& config);
  void OnEndOfStream() override;

 private:
  void OnSamples(const std::shared_ptr<const msgs::SurfaceSamples>& s);

  VoxelLearnerNodeParams params_;
  graph::OutputPort<msgs::IlluminationSnapshot>& snapshot_out_;
  graph::OutputPort<msgs::IlluminationSnapshot>& last_out_;
  graph::OutputPort<msgs::LearningStats>& stats_out_;
  std::unique_ptr<illum::VoxelVolume> volume_;
  uint64_t frames_ = 0;
  msgs::Header last_header_;
};

}  // namespace relume::nodes
