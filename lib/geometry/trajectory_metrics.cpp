#include "lib/geometry/trajectory_metrics.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include <Eigen/SVD>

namespace relume::geometry {

Eigen::Isometry3d AlignRigid(const std::vector<Eigen::Vector3d>& a,
                             const std::vector<Eigen::Vector3d>& b) {
  if (a.size() != b.size() || a.empty())
    throw std::invalid_argument("AlignRigid: need matched points");
  Eigen::Vector3d ca = Eigen::Vector3d::Zero(), cb = Eigen::Vector3d::Zero();
  for (size_t i = 0; i < a.size(); ++i) {
    ca += a[i];
    cb += b[i];
  }
  ca /= a.size();
  cb /= b.size();
  Eigen::Matrix3d S = Eigen::Matrix3d::Zero();
  for (size_t i = 0; i < a.size(); ++i) S += (b[i] - cb) * (a[i] - ca).transpose();
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(S, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d D = Eigen::Matrix3d::Identity();
  if ((svd.matrixU() * svd.matrixV().transpose()).determinant() < 0) D(2, 2) = -1;
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = svd.matrixU() * D * svd.matrixV().transpose();
  T.translation() = cb - T.linear() * ca;
  return T;
}

TrajectoryMetrics EvaluateTrajectory(const std::vector<io::StampedPose>& est,
                                     const std::vector<io::StampedPose>& gt, double max_diff_s,
                                     double delta_s) {
  TrajectoryMetrics m;
  m.estimated = est.size();
  m.ground_truth = gt.size();
  m.rpe_delta_s = delta_s;
  const int64_t max_diff = static_cast<int64_t>(max_diff_s * 1e9);
  std::vector<std::pair<const io::StampedPose*, const io::StampedPose*>> pairs;
  for (const auto& e : est) {
    auto it = std::lower_bound(gt.begin(), gt.end(), e.stamp_ns,
                               [](const io::StampedPose& p, int64_t s) { return p.stamp_ns < s; });
    const io::StampedPose* best = nullptr;
    if (it != gt.end()) best = &*it;
    if (it != gt.begin() &&
        (!best || e.stamp_ns - (it - 1)->stamp_ns < best->stamp_ns - e.stamp_ns)) {
      best = &*(it - 1);
    }
    if (best && std::llabs(best->stamp_ns - e.stamp_ns) <= max_diff) pairs.emplace_back(&e, best);
  }
  m.matched = pairs.size();
  if (pairs.empty()) return m;
  std::vector<Eigen::Vector3d> a, b;
  for (const auto& [e, g] : pairs) {
    a.push_back(e->world_from_camera.translation());
    b.push_back(g->world_from_camera.translation());
  }
  m.gt_from_estimate = pairs.size() >= 3 ? AlignRigid(a, b) : Eigen::Isometry3d::Identity();
  std::vector<double> err;
  double sq = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    const double e = (m.gt_from_estimate * a[i] - b[i]).norm();
    err.push_back(e);
    sq += e * e;
  }
  m.ate_rmse_m = std::sqrt(sq / err.size());
  double sum = 0;
  for (double e : err) sum += e;
  m.ate_mean_m = sum / err.size();
  m.ate_max_m = *std::max_element(err.begin(), err.end());
  std::nth_element(err.begin(), err.begin() + err.size() / 2, err.end());
  m.ate_median_m = err[err.size() / 2];

  // RPE: for each pair i, the matched pair j closest to t_i + delta (within max_diff of it).
  const int64_t delta = static_cast<int64_t>(delta_s * 1e9);
  double tsq = 0, rsq = 0;
  for (size_t i = 0; i < pairs.size(); ++i) {
    const int64_t target = pairs[i].first->stamp_ns + delta;
    size_t best = pairs.size();
    int64_t best_d = max_diff + 1;
    for (size_t j = i + 1; j < pairs.size(); ++j) {
      const int64_t d = std::llabs(pairs[j].first->stamp_ns - target);
      if (d < best_d) {
        best_d = d;
        best = j;
      }
      if (pairs[j].first->stamp_ns > target + max_diff) break;
    }
    if (best == pairs.size()) continue;
    const Eigen::Isometry3d dq =
        pairs[i].second->world_from_camera.inverse() * pairs[best].second->world_from_camera;
    const Eigen::Isometry3d dp =
        pairs[i].first->world_from_camera.inverse() * pairs[best].first->world_from_camera;
    const Eigen::Isometry3d E = dq.inverse() * dp;
    const double dt_s = (pairs[best].first->stamp_ns - pairs[i].first->stamp_ns) * 1e-9;
    const double t_err = E.translation().norm() / dt_s;
    const double r_err = Eigen::AngleAxisd(E.rotation()).angle() * 180.0 / M_PI / dt_s;
    tsq += t_err * t_err;
    rsq += r_err * r_err;
    ++m.rpe_pairs;
  }
  if (m.rpe_pairs > 0) {
    m.rpe_trans_rmse_m_per_s = std::sqrt(tsq / m.rpe_pairs);
    m.rpe_rot_rmse_deg_per_s = std::sqrt(rsq / m.rpe_pairs);
  }
  return m;
}

}  // namespace relume::geometry
