#include "lib/illum/rls.h"

#include <cmath>

#include <Eigen/Eigenvalues>

namespace relume::illum {

double ForgettingPower(double lambda, double w) {
  const double d = 1 - lambda;
  if (!(d >= 0 && d <= 0.05 && w > 0 && w <= 1)) return std::exp(w * std::log(lambda));
  // ln(1 - d) to d^7 (truncation d^8/8 < 5e-12), then exp(x) to x^6 for |x| <= 0.052, both
  // in Estrin's scheme: the update's critical path starts here.
  const double d2 = d * d, d4 = d2 * d2;
  const double ln = -d * ((1 + d / 2) + d2 * (1.0 / 3 + d / 4) + d4 * ((1.0 / 5 + d / 6) + d2 / 7));
  const double x = w * ln, x2 = x * x, x4 = x2 * x2;
  return (1 + x) + x2 * (1.0 / 2 + x / 6) + x4 * ((1.0 / 24 + x / 120) + x2 / 720);
}

bool RlsUpdate(RlsState* s, const Eigen::Vector3d& x, const Eigen::Vector3d& y, double w,
               const RlsParams& p, RlsStep* step) {
  if (!(w >= p.min_weight) || !std::isfinite(w) || !x.allFinite() || !y.allFinite()) return false;
  const double lambda = p.weighted_forgetting ? ForgettingPower(s->lambda, w) : s->lambda;
  const Eigen::Vector3d Px = s->P * x;
  const double denom = lambda / w + x.dot(Px);
  if (!(denom > 0) || !std::isfinite(denom)) return false;
  const Eigen::Vector3d K = Px * (1 / denom);  // = w P_new x  (Eq. 7's gain)
  const Eigen::Vector3d e = y - s->beta.transpose() * x;
  // Eq. 6: (P - K (P x)^T) / lambda, one triangle, mirrored.
  const double inv_lambda = 1 / lambda;
  Eigen::Matrix3d P;
  for (int i = 0; i < 3; ++i) {
    for (int j = i; j < 3; ++j) P(i, j) = P(j, i) = (s->P(i, j) - K[i] * Px[j]) * inv_lambda;
  }
  // trace >= largest eigenvalue: the eigen-solve runs only when the bound may be violated.
  if (P.trace() > p.p_max || !(P.diagonal().minCoeff() > 0)) {
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig;
    eig.computeDirect(P);
    Eigen::Vector3d l = eig.eigenvalues();
    if (l.maxCoeff() > p.p_max || l.minCoeff() <= 0) {
      l = l.cwiseMax(1e-12 * p.p_max).cwiseMin(p.p_max);
      P = eig.eigenvectors() * l.asDiagonal() * eig.eigenvectors().transpose();
      P = 0.5 * (P + P.transpose());
    }
  }
  if (!P.allFinite()) return false;
  s->P = P;
  s->beta += K * e.transpose();  // Eq. 7
  s->lambda = p.lambda_tau * s->lambda + (1 - p.lambda_tau) * p.lambda_final;
  ++s->updates;
  if (step) {
    step->e = e;
    step->K = K;
    step->lambda_eff = lambda;
  }
  return true;
}

}  // namespace relume::illum
