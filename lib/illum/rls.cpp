#include "lib/illum/rls.h"

#include <Eigen/Eigenvalues>

namespace relume::illum {

void ClampCovariance(Eigen::Matrix3d* P, double p_max) {
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig;
  eig.computeDirect(*P);
  Eigen::Vector3d l = eig.eigenvalues();
  if (l.maxCoeff() > p_max || l.minCoeff() <= 0) {
    l = l.cwiseMax(1e-12 * p_max).cwiseMin(p_max);
    const Eigen::Matrix3d Q = eig.eigenvectors() * l.asDiagonal() * eig.eigenvectors().transpose();
    // Symmetric to the bit (assigning 0.5 (P + P^T) to P in place would read entries it has
    // already overwritten).
    *P = 0.5 * (Q + Q.transpose());
  }
}

}  // namespace relume::illum
