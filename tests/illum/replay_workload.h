#pragma once
// A synthetic frame for ReplayModels: models on a tilted plane, each with its own samples drawn
// inside its support, radiance a smooth gradient plus stripes and noise, and a few hostile
// samples (saturated ones, a sample at the centre); ChangeLight brightens some models' samples.
// Shared by tests/illum and bench/replay_bench.

#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "lib/core/sample_flags.h"
#include "lib/illum/local_model.h"
#include "lib/illum/model_replay.h"

namespace relume::test {

struct ReplayWorkload {
  std::vector<illum::LocalModel> models;
  std::vector<Eigen::Vector3f> position_world, normal_world, radiance;
  std::vector<uint8_t> flags;
  std::vector<float> weight;  // empty: none (all 1)
  std::vector<uint32_t> list, offset;

  illum::ReplaySamples Samples() const {
    return {position_world.data(), normal_world.data(), radiance.data(), flags.data(),
            weight.empty() ? nullptr : weight.data()};
  }
  std::vector<illum::LocalModel*> Pointers(std::vector<illum::LocalModel>* copy) const {
    *copy = models;
    std::vector<illum::LocalModel*> p;
    for (auto& m : *copy) p.push_back(&m);
    return p;
  }
};

// `models` models, samples per model drawn uniformly from [min_samples, max_samples].
inline ReplayWorkload MakeReplayWorkload(size_t models, int min_samples, int max_samples,
                                         uint32_t seed, const illum::RlsParams& rls) {
  ReplayWorkload w;
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> U(-1, 1);
  std::normal_distribution<double> noise(0, 0.02);
  std::uniform_int_distribution<int> count(min_samples, max_samples);
  const Eigen::Vector3d origin(3.0, -2.0, 1.5);
  const Eigen::Vector3f n = Eigen::Vector3f(0.2f, 0.3f, 1.0f).normalized();
  const Eigen::Vector3f tu = n.unitOrthogonal(), tv = n.cross(tu);
  w.offset.push_back(0);
  for (size_t k = 0; k < models; ++k) {
    const double b = 0.004 + 0.004 * (U(rng) + 1);
    const Eigen::Vector3d c =
        origin + 0.5 * U(rng) * tu.cast<double>() + 0.5 * U(rng) * tv.cast<double>();
    w.models.push_back(illum::MakeModel(c, n, b, rls));
    const int s = count(rng);
    for (int j = 0; j < s; ++j) {
      const double du = 2 * b * U(rng), dv = 2 * b * U(rng);
      Eigen::Vector3d x = c + du * tu.cast<double>() + dv * tv.cast<double>();
      if (j == 0 && k % 7 == 0) x = c;  // at the centre: slopes unexcited
      const Eigen::Vector3d xa = x - origin;
      double L = 0.4 + 0.2 * xa.x() + 0.1 * std::sin(200 * xa.y()) + noise(rng);
      uint8_t f = 0;
      if (k % 13 == 0 && j % 3 == 0) {
        L = 1.0;
        f = core::kSampleSaturated;
      }
      w.list.push_back(static_cast<uint32_t>(w.position_world.size()));
      w.position_world.push_back(x.cast<float>());
      w.normal_world.push_back(n);
      w.radiance.push_back(Eigen::Vector3f(L, 0.8 * L, 0.6 * L));
      w.flags.push_back(f);
    }
    w.offset.push_back(static_cast<uint32_t>(w.list.size()));
  }
  return w;
}

// The light changes at every `every`-th model: its samples get `delta` brighter.
inline void ChangeLight(ReplayWorkload* w, size_t every, float delta) {
  for (size_t k = 0; k + 1 < w->offset.size(); k += every) {
    for (uint32_t j = w->offset[k]; j < w->offset[k + 1]; ++j) {
      w->radiance[w->list[j]] += Eigen::Vector3f::Constant(delta);
    }
  }
}

}  // namespace relume::test
