// The per-model update phase alone (ReplayModels), against its one-model-at-a-time reference
// (ReplayModelsReference: RlsUpdate and UpdateBandwidth), on one thread, in the same run, on
// tests/illum/replay_workload.h. Prints ns per (model, sample) pair, the ratio, and how far the
// two results differ.
//
//   replay_bench [models=20000] [rounds=7]
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <vector>

#include "tests/illum/replay_workload.h"

using namespace relume;
using Clock = std::chrono::steady_clock;

int main(int argc, char** argv) {
  const long models = argc > 1 ? std::atol(argv[1]) : 20000;
  const int rounds = argc > 2 ? std::atoi(argv[2]) : 7;
  if (models < 1 || rounds < 1) {
    std::fprintf(stderr, "usage: replay_bench [models>=1] [rounds>=1]\n");
    return 2;
  }
  illum::ReplayParams p;
  p.cos_gate = std::cos(p.gate.max_normal_angle_deg * M_PI / 180.0);
  p.change_ratio = 25;
  p.b_cap = 0.05;
  test::ReplayWorkload w = test::MakeReplayWorkload(models, 20, 42, 1, p.rls);
  const illum::ReplaySamples s = w.Samples();
  // Warm the models up (three frames of the same samples), so that bandwidth steps run.
  {
    std::vector<illum::LocalModel> warm;
    auto ptr = w.Pointers(&warm);
    for (int f = 0; f < 3; ++f)
      illum::ReplayModelsReference(p, s, ptr.data(), w.list.data(), w.offset.data(), 0, models);
    w.models = warm;
  }
  std::vector<double> t_ref, t_lanes;
  std::vector<illum::LocalModel> ref, lanes;
  for (int r = 0; r < rounds; ++r) {
    auto pr = w.Pointers(&ref);
    auto t0 = Clock::now();
    illum::ReplayModelsReference(p, s, pr.data(), w.list.data(), w.offset.data(), 0, models);
    t_ref.push_back(std::chrono::duration<double, std::nano>(Clock::now() - t0).count());
    auto pl = w.Pointers(&lanes);
    t0 = Clock::now();
    illum::ReplayModels(p, s, pl.data(), w.list.data(), w.offset.data(), 0, models);
    t_lanes.push_back(std::chrono::duration<double, std::nano>(Clock::now() - t0).count());
  }
  double db = 0, dbeta = 0;
  for (long k = 0; k < models; ++k) {
    db = std::max<double>(db, std::abs(ref[k].b - lanes[k].b) / ref[k].b);
    dbeta = std::max<double>(dbeta, (ref[k].rls.beta - lanes[k].rls.beta).cwiseAbs().maxCoeff());
  }
  std::sort(t_ref.begin(), t_ref.end());
  std::sort(t_lanes.begin(), t_lanes.end());
  const double pairs = w.list.size();
  const double a = t_ref[rounds / 2] / pairs, b = t_lanes[rounds / 2] / pairs;
  std::printf("replay of %ld models, %.0f pairs, one thread, median of %d rounds:\n", models, pairs,
              rounds);
  std::printf("  reference (one model at a time)  %6.1f ns/pair\n", a);
  std::printf("  lanes (ReplayModels)             %6.1f ns/pair   speed-up %.2fx\n", b, a / b);
  std::printf("  largest difference: b %.2g relative, beta %.2g\n", db, dbeta);
  return 0;
}
