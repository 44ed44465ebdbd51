#pragma once
// Synthetic surface samples for learning tests: points on planes with a known radiance field, as
// a camera at a given distance would sample them.

#include <functional>
#include <random>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "lib/illum/illumination_learner.h"

namespace relume::test {

struct SampleArrays {
  std::vector<Eigen::Vector3f> x, n, y;
  std::vector<uint8_t> flags;
  Eigen::Vector3d camera = Eigen::Vector3d::Zero();
  double focal_px = 500;

  illum::SampleBatch Batch() const {
    illum::SampleBatch b;
    b.position_world = x.data();
    b.normal_world = n.data();
    b.radiance = y.data();
    b.flags = flags.empty() ? nullptr : flags.data();
    b.count = x.size();
    b.camera_centre_world = camera;
    b.focal_px = focal_px;
    return b;
  }
  void Add(const Eigen::Vector3d& p, const Eigen::Vector3f& normal, const Eigen::Vector3f& value) {
    x.push_back(p.cast<float>());
    n.push_back(normal);
    y.push_back(value);
  }
};

// Samples on the plane origin + u e_u + v e_v for u, v in [-half, half] on a jittered grid of
// the given spacing; radiance(u, v) + Gaussian noise.
inline SampleArrays PlaneSamples(const Eigen::Vector3d& origin, const Eigen::Vector3d& e_u,
                                 const Eigen::Vector3d& e_v, double half, double spacing,
                                 const std::function<Eigen::Vector3f(double, double)>& radiance,
                                 double noise, std::mt19937& rng, double camera_distance = 2.0) {
  SampleArrays s;
  const Eigen::Vector3f normal = e_u.cross(e_v).normalized().cast<float>();
  s.camera = origin + camera_distance * normal.cast<double>();
  std::uniform_real_distribution<double> jitter(-0.5 * spacing, 0.5 * spacing);
  std::normal_distribution<float> N(0.0f, static_cast<float>(noise));
  for (double u = -half; u <= half; u += spacing) {
    for (double v = -half; v <= half; v += spacing) {
      const double uu = u + jitter(rng), vv = v + jitter(rng);
      Eigen::Vector3f L = radiance(uu, vv);
      if (noise > 0) L += Eigen::Vector3f(N(rng), N(rng), N(rng));
      s.Add(origin + uu * e_u + vv * e_v, normal, L);
    }
  }
  return s;
}

}  // namespace relume::test
