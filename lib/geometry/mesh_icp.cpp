#include "lib/geometry/mesh_icp.h"

#include <cmath>
#include <stdexcept>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>

#include "lib/geometry/surface_sampler.h"

namespace relume::geometry {

namespace {

struct Pass {
  Eigen::Matrix<double, 6, 6> A = Eigen::Matrix<double, 6, 6>::Zero();
  Eigen::Matrix<double, 6, 1> b = Eigen::Matrix<double, 6, 1>::Zero();
  double sq_sum = 0;
  int inliers = 0;
  int valid = 0;
};

// One linearisation at pose T: residual r = n . (T p - q). The twist (omega, v) rotates about the
// camera centre c and then translates, x -> R(omega)(x - c) + c + v, so its Jacobian
// [ (T p - c) x n , n ] has rotational columns of the size of the depth, not of the distance to
// the world origin; that keeps the normal equations conditioned anywhere in the world.
Pass Linearize(const EmbreeScene& scene, const PixelRayTable& table, const cv::Mat& depth,
               double depth_scale, const Eigen::Isometry3d& T, const std::vector<uint32_t>& pixels,
               const std::vector<float>& depth_m, double max_distance, double huber,
               std::vector<Ray>* rays, std::vector<Hit>* hits) {
  (void)depth;
  (void)depth_scale;
  CastPixelRays(scene, table, T, pixels, rays, hits);
  Pass pass;
  pass.valid = static_cast<int>(pixels.size());
  for (size_t i = 0; i < pixels.size(); ++i) {
    const Hit& h = (*hits)[i];
    if (!h.valid()) continue;
    const Eigen::Vector3d dir = (*rays)[i].direction.cast<double>();
    const Eigen::Vector3d o = (*rays)[i].origin.cast<double>();
    const Eigen::Vector3d P = o + static_cast<double>(depth_m[i]) * dir;  // measured, world
    const Eigen::Vector3d q = o + static_cast<double>(h.t) * dir;         // mesh, world
    if ((P - q).norm() > max_distance) continue;
    Eigen::Vector3d n = h.Ng.cast<double>();
    if (n.dot(dir) > 0) n = -n;
    const double r = n.dot(P - q);
    Eigen::Matrix<double, 6, 1> J;
    J << (P - o).cross(n), n;
    const double a = std::abs(r);
    const double w = a <= huber ? 1.0 : huber / a;
    pass.A += w * J * J.transpose();
    pass.b += w * J * r;
    pass.sq_sum += r * r;
    ++pass.inliers;
  }
  return pass;
}

// The update for twist xi about centre c.
Eigen::Isometry3d Exp(const Eigen::Matrix<double, 6, 1>& xi, const Eigen::Vector3d& c) {
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  const Eigen::Vector3d w = xi.head<3>();
  const double angle = w.norm();
  if (angle > 1e-12) R = Eigen::AngleAxisd(angle, w / angle).toRotationMatrix();
  Eigen::Isometry3d D = Eigen::Isometry3d::Identity();
  D.linear() = R;
  D.translation() = c + xi.tail<3>() - R * c;
  return D;
}

// Smallest over largest eigenvalue of the normal matrix with rotation scaled to metres at the
// mean depth: near 0 when the view leaves a direction unconstrained (one plane leaves three,
// two planes one).
double Conditioning(const Eigen::Matrix<double, 6, 6>& A, double mean_depth_m) {
  Eigen::Matrix<double, 6, 1> s;
  s << Eigen::Vector3d::Constant(1.0 / std::max(mean_depth_m, 1e-3)), Eigen::Vector3d::Ones();
  const Eigen::Matrix<double, 6, 6> B = s.asDiagonal() * A * s.asDiagonal();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 6, 6>> eig(B);
  const double hi = eig.eigenvalues().maxCoeff();
  return hi > 0 ? std::max(0.0, eig.eigenvalues().minCoeff()) / hi : 0.0;
}

}  // namespace

IcpResult AlignDepthToMesh(const EmbreeScene& scene, const PixelRayTable& table,
                           const cv::Mat& depth, double depth_scale,
                           const Eigen::Isometry3d& initial, const IcpParams& params) {
  if (depth.type() != CV_16UC1 || depth.cols != table.width() || depth.rows != table.height()) {
    throw std::invalid_argument(
        "AlignDepthToMesh: depth must be CV_16UC1 of the calibration's size");
  }
  if (!initial.matrix().allFinite())
    throw std::invalid_argument("AlignDepthToMesh: initial pose is not finite");
  if (params.levels.empty()) throw std::invalid_argument("AlignDepthToMesh: no levels");
  IcpResult result;
  Eigen::Isometry3d T = initial;
  std::vector<uint32_t> pixels;
  std::vector<float> depth_m;
  std::vector<Ray> rays;
  std::vector<Hit> hits;
  Pass last;
  for (const IcpLevel& level : params.levels) {
    pixels.clear();
    depth_m.clear();
    for (int v = level.pixel_stride / 2; v < depth.rows; v += level.pixel_stride) {
      const uint16_t* row = depth.ptr<uint16_t>(v);
      for (int u = level.pixel_stride / 2; u < depth.cols; u += level.pixel_stride) {
        const double z = row[u] / depth_scale;
        if (row[u] == 0 || z < params.min_depth_m || z > params.max_depth_m) continue;
        pixels.push_back(static_cast<uint32_t>(v * depth.cols + u));
        depth_m.push_back(static_cast<float>(z));
      }
    }
    if (pixels.size() < 6) break;
    for (int it = 0; it < level.iterations; ++it) {
      last = Linearize(scene, table, depth, depth_scale, T, pixels, depth_m, level.max_distance_m,
                       params.huber_m, &rays, &hits);
      ++result.iterations;
      if (last.inliers < 6) break;
      // Levenberg damping scaled to the problem keeps unconstrained directions at zero instead
      // of letting them run.
      Eigen::Matrix<double, 6, 6> A = last.A;
      A.diagonal().array() += 1e-9 * A.diagonal().maxCoeff() + 1e-12;
      const Eigen::Matrix<double, 6, 1> xi = A.ldlt().solve(-last.b);
      if (!xi.allFinite()) break;
      T = Exp(xi, T.translation()) * T;
      T.linear() = Eigen::Quaterniond(T.rotation()).normalized().toRotationMatrix();
      if (xi.norm() < params.stop_twist) break;
    }
  }
  // Score the final pose at the finest level.
  last = Linearize(scene, table, depth, depth_scale, T, pixels, depth_m,
                   params.levels.back().max_distance_m, params.huber_m, &rays, &hits);
  double mean_depth = 0;
  for (float z : depth_m) mean_depth += z;
  mean_depth /= std::max<size_t>(1, depth_m.size());
  result.conditioning = Conditioning(last.A, mean_depth);
  result.degenerate = result.conditioning < params.min_conditioning;
  result.world_from_camera = T;
  result.inliers = last.inliers;
  result.inlier_ratio = last.valid > 0 ? static_cast<double>(last.inliers) / last.valid : 0.0;
  result.rms_m = last.inliers > 0 ? std::sqrt(last.sq_sum / last.inliers) : INFINITY;
  result.ok = T.matrix().allFinite() && result.inlier_ratio >= params.min_inlier_ratio &&
              result.rms_m <= params.max_rms_m && !result.degenerate;
  return result;
}

}  // namespace relume::geometry
