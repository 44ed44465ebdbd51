#pragma once
// illumination_learner: learns the room's outgoing radiance online (lib/illum; method.md
// sections 2 and 3). Its defaults are illum::LearnerParams' and IlluminationLearnerNodeParams'.
//
//   inputs:
//     samples : SurfaceSamples  [blocking(4)]  frames with status != ok are skipped
//   outputs:
//     snapshot : IlluminationSnapshot  one per input frame, a field every snapshot_every learned
//                                      frames (the others null); then the last field, marked last
//     last : IlluminationSnapshot  the last field alone, once, after the input has ended: for
//                                  consumers that need only the learned result (an offline
//                                  renderer), so that they hold no field while learning goes on
//     feedback : ImageMsg  "feedback": the Eq. 4 estimate at this frame's pixels, linear BGR
//                          float, NaN where none; every feedback_every frames, while some node
//                          reads it or the confidence
//     confidence : ImageMsg  "confidence": how far to trust the estimate at this frame's pixels,
//                            mono float in [0, 1] (lib/illum/confidence.h), 0 where no model
//                            answers ("scan here next"), NaN off the mesh; with each feedback
//     stats : LearningStats  one per input frame, with the gain the frame was divided by, its
//                            pose and depth (for a scorer's view gains), and what the
//                            feedback and confidence images cost
//   parameters:
//     eps : double = 0.1  neighbour weight threshold
//     search_radius_m : double = 0.2 [m]  neighbour search radius
//     lambda_initial : double = 0.97  initial forgetting factor
//     lambda_final : double = 0.9999  final forgetting factor
//     lambda_tau : double = 0.99  forgetting schedule rate
//     p_initial : double = 100000  initial P = p_initial I
//     p_max : double = 100000  eigenvalue bound on P
//     gamma2 : double = 1e-18 [m^4]  Eq. 8 penalty on small b (the paper's 1e-10 in cm^4)
//     learning_rate : double = 1  bandwidth SGD rate
//     adaptive_bandwidth : bool = true  false: constant bandwidth (the paper's ablation)
//     initial_bandwidth_px : double = 1.5 [px]  initial b in pixel footprints
//     b_min : double = 0.0001 [m]  smallest bandwidth
//     b_max : double = 0.09 [m]  largest bandwidth
//     max_normal_angle_deg : double = 30 [deg]  weight gate on normals
//     plane_distance_bandwidths : double = 0.5 [b]  weight gate on the plane distance
//     tau_max : double = 0.95  saturation threshold on intercepts
//     change_ratio : double = 25  change detection; 0 = off
//     robust_k : double = 10  Huber weight beyond this many RMS errors; 0 = off
//     memory_budget_mb : double = 0 [MB]  most memory the models may take; 0 = no limit
//     budget_widen : double = 1.25  new models this much wider each time the budget costs
//                                   models that were not redundant; 1 = off
//     feedback_every : int = 1 [frames]  feedback image rate; 0 = never
//     feedback_stride : int = 1 [px]  field asked at every n-th pixel of every n-th row, the
//                                     pixels between blended from those on their surface (a
//                                     multiple of the ray-caster's pixel_stride); 1 = every
//                                     pixel
//     snapshot_every : int = 1 [frames]  a field every n learned frames; 0 = only after the last
//     feedback_in_frame_units : bool = true  the feedback at the frame's exposure (its fitted
//                                            gain and reported exposure), as the camera saw
//                                            it; false: in the field's units
//     photometric_gain : bool = true  fit a per-frame RGB gain to the field
//     load : string = ""  model file to start from
//     save : string = ""  model file to write at the end

#include <memory>
#include <string>
#include <vector>

#include "lib/graph/message_pool.h"
#include "lib/graph/node.h"
#include "lib/illum/feedback_image.h"
#include "lib/illum/frame_gain.h"
#include "lib/illum/illumination_learner.h"
#include "msgs/illumination_snapshot.h"
#include "msgs/image_msg.h"
#include "msgs/learning_stats.h"
#include "msgs/surface_samples.h"

namespace relume::nodes {

// What the node adds to the learner.
struct IlluminationLearnerNodeParams {
  int feedback_every = 1;
  int snapshot_every = 1;
  // Under auto exposure the field keeps the first frames' scale while the frame moves: beside
  // the frame, a feedback at the field's scale would look wrongly learned.
  bool feedback_in_frame_units = true;
  // On: a camera that holds its exposure never moves a fit past FrameGainParams's activation
  // step, so nothing is applied to it (room_a and room_c score as with it off), and one that
  // does not would otherwise teach the field its exposure changes as light. A calibration with
  // exposure_fixed skips the fit.
  bool photometric_gain = true;
  std::string load, save;
};

class IlluminationLearnerNode : public graph::Node {
 public:
  explicit IlluminationLearnerNode(const graph::NodeConfig& config);
  void Start() override;
  void OnEndOfStream() override;

 private:
  void OnSamples(const std::shared_ptr<const msgs::SurfaceSamples>& s);
  // Returns the milliseconds the two images took. gain_rgb: the field's radiance to the
  // feedback's units.
  double PublishFeedback(const msgs::SurfaceSamples& s, const illum::IlluminationField& field,
                         const Eigen::Vector3d& gain_rgb);

  illum::LearnerParams params_;
  IlluminationLearnerNodeParams node_;
  graph::OutputPort<msgs::IlluminationSnapshot>& snapshot_out_;
  graph::OutputPort<msgs::IlluminationSnapshot>& last_out_;
  graph::OutputPort<msgs::ImageMsg>& feedback_out_;
  graph::OutputPort<msgs::ImageMsg>& confidence_out_;
  graph::OutputPort<msgs::LearningStats>& stats_out_;
  std::unique_ptr<illum::IlluminationLearner> learner_;
  uint64_t frames_ = 0, skipped_ = 0;
  msgs::Header last_header_;
  double total_ms_ = 0;
  double feedback_ms_ = 0;
  std::vector<double> feedback_each_ms_;  // for the median
  uint64_t feedbacks_ = 0;
  uint64_t pruned_redundant_ = 0, pruned_for_budget_ = 0, orphans_over_budget_ = 0;
  uint64_t deferred_over_budget_ = 0;
  illum::FrameGainTracker gain_;
  // The last learned frame's gain, which a frame that was not learned is shown at.
  Eigen::Vector3d last_gain_rgb_ = Eigen::Vector3d::Ones();
  std::vector<Eigen::Vector3f> scaled_radiance_;          // a frame's radiance divided by its gain
  std::unique_ptr<illum::FeedbackImage> feedback_image_;  // its buffers kept between frames
  // The two images, written over once no consumer holds them or their pixels: made anew, each
  // feedback at room_a's size faulted 1,200 pages in (7.5 ms) whenever it came every 10th frame.
  graph::MessagePool<msgs::ImageMsg> feedback_pool_{4}, confidence_pool_{4};
};

}  // namespace relume::nodes
