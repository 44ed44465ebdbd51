#pragma once
// The TUM RGB-D benchmark's trajectory metrics (Sturm et al. 2012):
//  - ATE: absolute trajectory error, RMSE of translation after the rigid (no scale) alignment of
//    the estimate to the ground truth that minimises it (Horn / Umeyama);
//  - RPE: relative pose error over a fixed time delta, as translational [m/s] and rotational
//    [deg/s] drift.
// Stamps are associated by nearest neighbour within max_difference_s.

#include <string>
#include <vector>

#include "lib/io/rgbd_dataset.h"

namespace relume::geometry {

struct TrajectoryMetrics {
  size_t estimated = 0;  // poses in the estimate
  size_t ground_truth = 0;
  size_t matched = 0;  // estimate poses associated with a ground-truth pose
  double ate_rmse_m = 0, ate_mean_m = 0, ate_median_m = 0, ate_max_m = 0;
  size_t rpe_pairs = 0;
  double rpe_delta_s = 1.0;
  double rpe_trans_rmse_m_per_s = 0;
  double rpe_rot_rmse_deg_per_s = 0;
  Eigen::Isometry3d gt_from_estimate = Eigen::Isometry3d::Identity();  // the ATE alignment
};

TrajectoryMetrics EvaluateTrajectory(const std::vector<io::StampedPose>& estimate,
                                     const std::vector<io::StampedPose>& ground_truth,
                                     double max_difference_s = 0.02, double rpe_delta_s = 1.0);

// Rigid transform B_from_A minimising sum |B_from_A a_i - b_i|^2 (Umeyama without scale).
Eigen::Isometry3d AlignRigid(const std::vector<Eigen::Vector3d>& a,
                             const std::vector<Eigen::Vector3d>& b);

}  // namespace relume::geometry
