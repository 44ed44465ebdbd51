#pragma once
// LearningStats: what one frame of illumination learning did and cost.

#include <array>
#include <cstdint>

#include <Eigen/Geometry>

#include "msgs/header.h"

namespace relume::msgs {

struct LearningStats {
  static constexpr const char* kTypeName = "LearningStats";
  Header header;         // stamp of the frame learned from
  bool learned = false;  // false: the frame was skipped (its pose was not ok, or no samples)
  uint64_t models = 0;
  uint64_t created = 0;
  uint64_t samples_used = 0;
  uint64_t samples_rejected_nonfinite = 0;
  uint64_t pairs = 0;  // (model, sample) updates
  // The memory budget's work this frame (illum::LearnStats): models removed as redundant or for
  // room, samples left unmodelled until there is room, and samples left unlearned because the
  // frame's buffers had no room for their pairs.
  uint64_t pruned_redundant = 0, pruned_for_budget = 0, orphans_over_budget = 0;
  uint64_t deferred_over_budget = 0;
  double learn_ms = 0;
  double raycast_ms = 0;  // what the frame's samples cost upstream (SurfaceSamples)
  uint64_t model_bytes = 0;
  uint64_t peak_model_bytes = 0;  // the most the estimator has held, within a frame included
  double feedback_ms = 0;         // the feedback and confidence images, when the frame had them
  // The photometric gain (measured / learned, RGB) the frame was divided by before it was
  // learned: fitted to this frame (gain_estimated), or the last one fitted.
  bool gain_estimated = false;
  std::array<double, 3> gain_rgb = {1, 1, 1};
  // The frame's reported exposure over the reference its samples were scaled to
  // (SurfaceSamples): gain_rgb times this is the frame's camera units over the field's.
  double exposure_relative = 1;
  // Where the frame was learned from, and its samples' mean distance (0: not learned), so that
  // a held-out view can be compared with the frames that saw what it sees.
  Eigen::Isometry3d world_from_camera = Eigen::Isometry3d::Identity();
  double mean_depth_m = 0;
};

}  // namespace relume::msgs
