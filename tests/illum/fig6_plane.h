#pragma once
// The paper's Fig. 6 setting on a synthetic plane: a step edge and high-frequency stripes, seen
// by a static 500 px camera at 2 m (4 mm pixel footprint) with Gaussian noise. Shared by the
// adaptive-bandwidth test (tests/illum/learner_test.cpp) and bench/bandwidth_bench.
//
// Radiance on z = 0 (normal +z): u >= 0 flat 0.75; u < 0 stripes along v, square (period 2 cm,
// 0.1 / 0.4) for v < 0 and sinusoidal (period 4 cm, 0.25 +- 0.15) for v >= 0. So a 0.5 step
// edge runs along u = 0.

#include <algorithm>
#include <chrono>
#include <cmath>
#include <random>
#include <vector>

#include <Eigen/Core>

#include "lib/illum/illumination_learner.h"

namespace relume::test {

inline double Fig6Radiance(double u, double v) {
  if (u >= 0) return 0.75;
  if (v < 0) return std::fmod(-v, 0.02) < 0.01 ? 0.4 : 0.1;
  return 0.25 + 0.15 * std::sin(2 * M_PI * v / 0.04);
}

struct Fig6Score {
  enum Region { kAll, kSquare, kSine, kFlat, kEdge };  // kEdge: within 1 cm of u = 0
  static constexpr const char* kRegionNames[5] = {"all", "square", "sine", "flat", "edge"};
  size_t models = 0;
  double ms_per_frame = 0;
  double rmse[5] = {};
  double coverage = 0;
  double mean_b_mm[3] = {};  // models centred on the stripes, the edge, the flat half
};

inline Fig6Score LearnFig6Plane(const illum::LearnerParams& params, int frames, double noise,
                                unsigned seed = 7) {
  illum::IlluminationLearner learner(params);
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> jitter(-0.002, 0.002);
  std::normal_distribution<float> N(0.0f, static_cast<float>(noise));
  double ms = 0;
  for (int f = 0; f < frames; ++f) {
    std::vector<Eigen::Vector3f> x, n, y;
    for (double u = -0.15; u <= 0.15; u += 0.004) {
      for (double v = -0.15; v <= 0.15; v += 0.004) {
        const double uu = u + jitter(rng), vv = v + jitter(rng);
        x.emplace_back(static_cast<float>(uu), static_cast<float>(vv), 0.0f);
        n.push_back(Eigen::Vector3f::UnitZ());
        const float L = static_cast<float>(Fig6Radiance(uu, vv));
        y.emplace_back(L + N(rng), L + N(rng), L + N(rng));
      }
    }
    illum::SampleBatch b;
    b.position_world = x.data();
    b.normal_world = n.data();
    b.radiance = y.data();
    b.count = x.size();
    b.camera_centre_world = Eigen::Vector3d(0, 0, 2);
    b.focal_px = 500;
    const auto t0 = std::chrono::steady_clock::now();
    learner.LearnFrame(b);
    ms += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  }
  Fig6Score s;
  s.models = learner.models();
  s.ms_per_frame = ms / frames;
  double sq[5] = {}, cnt[5] = {}, points = 0;
  for (double u = -0.13; u <= 0.13; u += 0.001) {
    for (double v = -0.13; v <= 0.13; v += 0.001) {
      ++points;
      Eigen::Vector3d L;
      if (!learner.Query(Eigen::Vector3d(u, v, 0), Eigen::Vector3f::UnitZ(), &L)) continue;
      const double e2 = std::pow(L.x() - Fig6Radiance(u, v), 2);
      const int region = std::abs(u) < 0.01 ? Fig6Score::kEdge
                         : u >= 0           ? Fig6Score::kFlat
                         : v < 0            ? Fig6Score::kSquare
                                            : Fig6Score::kSine;
      sq[Fig6Score::kAll] += e2, ++cnt[Fig6Score::kAll];
      sq[region] += e2, ++cnt[region];
    }
  }
  for (int k = 0; k < 5; ++k) s.rmse[k] = std::sqrt(sq[k] / std::max(1.0, cnt[k]));
  s.coverage = cnt[Fig6Score::kAll] / points;
  double bs[3] = {}, bn[3] = {};
  for (size_t i = 0; i < learner.models(); ++i) {
    const auto& m = learner.model(i);
    const int k = std::abs(m.x_c.x()) < 0.01 ? 1 : m.x_c.x() < 0 ? 0 : 2;
    bs[k] += m.b, ++bn[k];
  }
  for (int k = 0; k < 3; ++k) s.mean_b_mm[k] = 1e3 * bs[k] / std::max(1.0, bn[k]);
  return s;
}

}  // namespace relume::test
