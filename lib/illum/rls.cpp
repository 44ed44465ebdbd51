#include "lib/illum/rls.h"

#include <cmath>

#include <Eigen/Eigenvalues>

namespace relume::illum {

bool RlsUpdate(RlsState* s, const Eigen::Vector3d& x, const Eigen::Vector3d& y, double w,
               const RlsParams& p, Eigen::Vector3d* a_priori_error) {
  if (!(w >= p.min_weight) || !std::isfinite(w) || !x.allFinite() || !y.allFinite()) return false;
  const double lambda = p.weighted_forgetting ? std::exp(w * std::log(s->lambda)) : s->lambda;
  const Eigen::Vector3d Px = s->P * x;
  const double denom = lambda / w + x.dot(Px);
  if (!(denom > 0) || !std::isfinite(denom)) return false;
  const Eigen::Vector3d K = Px / denom;  // = w P_new x  (Eq. 7's gain)
  const Eigen::Vector3d e = y - s->beta.transpose() * x;
  // Eq. 6 in Joseph form, with the measurement variance lambda / w that the gain assumes:
  // ((I - K x^T) P (I - K x^T)^T + (lambda / w) K K^T) / lambda.
  const Eigen::Matrix3d A = Eigen::Matrix3d::Identity() - K * x.transpose();
  Eigen::Matrix3d P = (A * s->P * A.transpose() + (lambda / w) * (K * K.transpose())) / lambda;
  P = 0.5 * (P + P.transpose());
  // trace >= largest eigenvalue: the eigen-solve runs only when the bound may be violated.
  if (P.trace() > p.p_max || !(P.diagonal().minCoeff() > 0)) {
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig;
    eig.computeDirect(P);
    Eigen::Vector3d l = eig.eigenvalues();
    if (l.maxCoeff() > p.p_max || l.minCoeff() <= 0) {
      l = l.cwiseMax(1e-12 * p.p_max).cwiseMin(p.p_max);
      P = eig.eigenvectors() * l.asDiagonal() * eig.eigenvectors().transpose();
    }
  }
  if (!P.allFinite()) return false;
  s->P = P;
  s->beta += K * e.transpose();  // Eq. 7
  s->lambda = p.lambda_tau * s->lambda + (1 - p.lambda_tau) * p.lambda_final;
  ++s->updates;
  if (a_priori_error) *a_priori_error = e;
  return true;
}

}  // namespace relume::illum
