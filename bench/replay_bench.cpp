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
  // Every kernel this CPU supports, each against the reference timed in the same rounds.
  std::vector<illum::ReplayIsa> isas;
  for (auto isa : {illum::ReplayIsa::kSse2, illum::ReplayIsa::kAvx2, illum::ReplayIsa::kAvx512})
    if (illum::ReplayIsaSupported(isa)) isas.push_back(isa);
  std::vector<double> t_ref;
  std::vector<std::vector<double>> t_lanes(isas.size());
  std::vector<illum::LocalModel> ref, lanes;
  double db = 0, dbeta = 0;
  for (int r = 0; r < rounds; ++r) {
    auto pr = w.Pointers(&ref);
    auto t0 = Clock::now();
    illum::ReplayModelsReference(p, s, pr.data(), w.list.data(), w.offset.data(), 0, models);
    t_ref.push_back(std::chrono::duration<double, std::nano>(Clock::now() - t0).count());
    for (size_t k = 0; k < isas.size(); ++k) {
      auto pl = w.Pointers(&lanes);
      t0 = Clock::now();
      illum::ReplayModels(p, s, pl.data(), w.list.data(), w.offset.data(), 0, models, isas[k]);
      t_lanes[k].push_back(std::chrono::duration<double, std::nano>(Clock::now() - t0).count());
      for (long m = 0; m < models; ++m) {
        db = std::max<double>(db, std::abs(ref[m].b - lanes[m].b) / ref[m].b);
        dbeta =
            std::max<double>(dbeta, (ref[m].rls.beta - lanes[m].rls.beta).cwiseAbs().maxCoeff());
      }
    }
  }
  const double pairs = w.list.size();
  auto median = [&](std::vector<double> t) {
    std::sort(t.begin(), t.end());
    return t[t.size() / 2] / pairs;
  };
  const double a = median(t_ref);
  std::printf("replay of %ld models, %.0f pairs, one thread, median of %d rounds:\n", models, pairs,
              rounds);
  std::printf("  reference (one model at a time)  %6.1f ns/pair\n", a);
  for (size_t k = 0; k < isas.size(); ++k) {
    const double b = median(t_lanes[k]);
    std::printf("  lanes, %-6s kernel%s     %6.1f ns/pair   speed-up %.2fx\n",
                illum::ReplayIsaName(isas[k]),
                isas[k] == illum::BestReplayIsa() ? " (used)" : "       ", b, a / b);
  }
  std::printf("  largest difference from the reference: b %.2g relative, beta %.2g\n", db, dbeta);
  return 0;
}
