#pragma once
// Weighted recursive least squares with a forgetting factor (paper Eq. 6-7), in a numerically
// stable form (method.md section 3):
//   - P and beta in double; the covariance update in Joseph form, then symmetrised, so P stays
//     symmetric positive semi-definite under round-off;
//   - forgetting by weight, lambda_eff = lambda^w, so that fringe samples (w -> 0) neither teach
//     nor forget, and do not inflate P;
//   - P bounded above by p_max (an eigenvalue clamp, as EFRA bounds it): directions no sample
//     excites (a static camera, collinear samples, samples at the centre) cannot wind up, so a
//     later sample cannot make the slopes burst;
//   - non-finite input is refused before it touches the state.
// The forgetting factor follows RFWR's schedule lambda <- tau lambda + (1 - tau) lambda_final.

#include <Eigen/Core>

namespace relume::illum {

struct RlsParams {
  double lambda_initial = 0.97;
  double lambda_final = 0.9999;
  double lambda_tau = 0.99;  // per update
  double p_initial = 1e5;    // P = p_initial I for a new model (the paper's 1e5)
  double p_max = 1e5;        // eigenvalue bound on P
  bool weighted_forgetting = true;
  double min_weight = 1e-6;  // smaller weights carry no information: skipped
};

// One model's estimator: xtilde = [1, u, v] -> y (three colour channels share P).
struct RlsState {
  Eigen::Matrix3d P = Eigen::Matrix3d::Identity();
  Eigen::Matrix3d beta =
      Eigen::Matrix3d::Zero();  // column c: [intercept, slope_u, slope_v] of channel c
  double lambda = 0.97;
  uint64_t updates = 0;

  static RlsState Initial(const RlsParams& p) {
    RlsState s;
    s.P = p.p_initial * Eigen::Matrix3d::Identity();
    s.lambda = p.lambda_initial;
    return s;
  }
  Eigen::Vector3d Predict(const Eigen::Vector3d& xtilde) const { return beta.transpose() * xtilde; }
};

// Returns false (state untouched) for non-finite input or a negligible weight. On return,
// *a_priori_error (if given) is y - beta_old^T xtilde.
bool RlsUpdate(RlsState* s, const Eigen::Vector3d& xtilde, const Eigen::Vector3d& y, double w,
               const RlsParams& params, Eigen::Vector3d* a_priori_error = nullptr);

}  // namespace relume::illum
