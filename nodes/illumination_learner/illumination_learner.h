#pragma once
// illumination_learner: learns the room's outgoing radiance online (lib/illum).
//
//   inputs:   samples : SurfaceSamples        [blocking(4)] frames with status != ok are skipped
//   outputs:  snapshot : IlluminationSnapshot  one per input frame, versioned, copy-on-write
//             feedback : ImageMsg              "feedback": the Eq. 4 estimate at this frame's
//                                              pixels, linear BGR float, NaN where none; every
//                                              feedback_every frames (0 = never)
//             stats : LearningStats            one per input frame
//   params (method.md section 2; defaults are the paper's where it gives them):
//     eps (0.1), search_radius_m (0.2 m), lambda_initial (0.97), lambda_final (0.9999),
//     lambda_tau (0.99), p_initial (1e5), p_max (1e5), gamma2 (1e-18 m^4: the paper's 1e-10 in cm^4),
//     learning_rate (3), adaptive_bandwidth (true; false = the paper's ablation),
//     initial_bandwidth_px (1.5 px footprints), b_min (1e-4 m), b_max (0.09 m),
//     max_normal_angle_deg (30 deg), plane_distance_bandwidths (0.5), tau_max (0.95),
//     change_ratio (25; 0 = off), feedback_every (1 frame),
//     load ("" or a model file to start from), save ("" or a model file written at the end)

#include <memory>

#include "lib/graph/node.h"
#include "lib/illum/illumination_learner.h"
#include "msgs/illumination_snapshot.h"
#include "msgs/image_msg.h"
#include "msgs/learning_stats.h"
#include "msgs/surface_samples.h"

namespace relume::nodes {

class IlluminationLearnerNode : public graph::Node {
 public:
  explicit IlluminationLearnerNode(const graph::NodeConfig& config);
  void Start() override;
  void OnEndOfStream() override;

 private:
  void OnSamples(const std::shared_ptr<const msgs::SurfaceSamples>& s);

  illum::LearnerParams params_;
  int feedback_every_;
  std::string load_path_, save_path_;
  graph::OutputPort<msgs::IlluminationSnapshot>& snapshot_out_;
  graph::OutputPort<msgs::ImageMsg>& feedback_out_;
  graph::OutputPort<msgs::LearningStats>& stats_out_;
  std::unique_ptr<illum::IlluminationLearner> learner_;
  uint64_t frames_ = 0, skipped_ = 0;
  double total_ms_ = 0;
};

}  // namespace relume::nodes
