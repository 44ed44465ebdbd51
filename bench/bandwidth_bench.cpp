// The paper's Fig. 6 claim, measured: adaptive bandwidth against constant bandwidth at a matched
// model count, on tests/illum/fig6_plane.h (a step edge, square and sinusoidal stripes, noise).
// Constant bandwidth runs at several initial bandwidths, and its error is interpolated in log
// model count to the adaptive run's count. All runs are in this one process, side by side.
//
//   bandwidth_bench [frames=60] [noise=0.02] [adaptive_b0_px=1.5] [learning_rate] [gamma2_m4]
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <vector>

#include "tests/illum/fig6_plane.h"

using namespace relume;
using test::Fig6Score;

namespace {

void Print(const char* what, double b0_px, const Fig6Score& s) {
  std::printf("  %-9s b0 %4.2f px %6zu models %6.2f ms/frame  rmse", what, b0_px, s.models,
              s.ms_per_frame);
  for (double e : s.rmse) std::printf(" %7.4f", e);
  std::printf("   mean b mm %5.2f %5.2f %5.2f\n", s.mean_b_mm[0], s.mean_b_mm[1], s.mean_b_mm[2]);
}

}  // namespace

int main(int argc, char** argv) {
  const int frames = argc > 1 ? std::atoi(argv[1]) : 60;
  const double noise = argc > 2 ? std::atof(argv[2]) : 0.02;
  const double b0 = argc > 3 ? std::atof(argv[3]) : 1.5;
  illum::LearnerParams p;
  if (argc > 4) p.bandwidth.learning_rate = std::atof(argv[4]);
  if (argc > 5) p.bandwidth.gamma2 = std::atof(argv[5]);
  if (frames < 1 || !(noise >= 0) || !(b0 > 0) || !(p.bandwidth.learning_rate >= 0) ||
      !(p.bandwidth.gamma2 >= 0) || !std::isfinite(p.bandwidth.gamma2)) {
    std::fprintf(stderr,
                 "usage: bandwidth_bench [frames>=1] [noise>=0] [adaptive_b0_px>0] "
                 "[learning_rate>=0] [gamma2_m4>=0]\n");
    return 2;
  }
  std::printf("bandwidth: %d frames of a static view, noise %.3f, learning rate %g; rmse:", frames,
              noise, p.bandwidth.learning_rate);
  for (const char* c : Fig6Score::kRegionNames) std::printf(" %s", c);
  std::printf("; mean b: stripes, edge, flat\n");
  p.bandwidth.adaptive = false;
  p.initial_bandwidth_px = 1.0;
  test::LearnFig6Plane(p, 1, noise);  // warm the thread pool before anything is timed
  p.bandwidth.adaptive = true;
  p.initial_bandwidth_px = b0;
  const Fig6Score a = test::LearnFig6Plane(p, frames, noise);
  Print("adaptive", b0, a);
  std::vector<Fig6Score> c;
  p.bandwidth.adaptive = false;
  for (double px : {0.75, 1.0, 1.25, 1.5, 2.0, 3.0}) {
    p.initial_bandwidth_px = px;
    c.push_back(test::LearnFig6Plane(p, frames, noise));
    Print("constant", px, c.back());
  }
  std::sort(c.begin(), c.end(), [](const auto& x, const auto& y) { return x.models < y.models; });
  size_t k = 1;
  while (k + 1 < c.size() && c[k].models < a.models) ++k;
  const double lo = std::log(static_cast<double>(c[k - 1].models));
  const double hi = std::log(static_cast<double>(c[k].models));
  const double t = std::clamp((std::log(static_cast<double>(a.models)) - lo) / (hi - lo), 0.0, 1.0);
  std::printf("  at %zu models, adaptive / constant rmse:", a.models);
  for (int r = 0; r < 5; ++r) {
    const double matched = (1 - t) * c[k - 1].rmse[r] + t * c[k].rmse[r];
    std::printf(" %s %.3f", Fig6Score::kRegionNames[r], a.rmse[r] / matched);
  }
  std::printf(" (below 1: adaptive better)\n");
  return 0;
}
