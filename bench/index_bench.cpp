// Neighbour index over model centres: the hashed uniform grid (lib/illum/model_grid.h) against
// FLANN's incremental kd-tree, on the same points and queries, in the same run.
//
//   index_bench [models=150000] [queries=300000]
//
// Models lie on the walls of a 4 x 5 x 2.6 m room with bandwidths of 0.5-1.5 cm (as learning on
// room_a produces); queries are surface points, as a 640x480 frame gives. Both indexes are built
// incrementally, in 90 batches as frames would create them, and answer "which models weigh more
// than eps here": the grid by its one cell, FLANN by a radius search of the largest support.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <random>

#include <flann/flann.hpp>

#include "lib/illum/local_model.h"
#include "lib/illum/model_grid.h"

using Clock = std::chrono::steady_clock;
static double Ms(Clock::time_point a) {
  return std::chrono::duration<double, std::milli>(Clock::now() - a).count();
}

int main(int argc, char** argv) {
  using namespace relume::illum;
  const size_t n_models = argc > 1 ? std::atol(argv[1]) : 150000;
  const size_t n_queries = argc > 2 ? std::atol(argv[2]) : 300000;
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> U(0, 1), B(0.005, 0.015);
  auto on_wall = [&]() {
    // Floor, ceiling and four walls, area-weighted.
    const double a = U(rng), s = U(rng), t = U(rng);
    if (a < 0.3) return Eigen::Vector3d(-2 + 4 * s, -2.5 + 5 * t, a < 0.15 ? 0.0 : 2.6);
    if (a < 0.65) return Eigen::Vector3d(a < 0.475 ? -2.0 : 2.0, -2.5 + 5 * s, 2.6 * t);
    return Eigen::Vector3d(-2 + 4 * s, a < 0.825 ? -2.5 : 2.5, 2.6 * t);
  };
  std::vector<Eigen::Vector3d> centre(n_models);
  std::vector<double> b(n_models);
  for (size_t i = 0; i < n_models; ++i) {
    centre[i] = on_wall();
    b[i] = B(rng);
  }
  std::vector<Eigen::Vector3d> query(n_queries);
  for (auto& q : query) q = on_wall();
  const double eps = 0.1, k = std::sqrt(2 * std::log(1 / eps));
  const double support_max = 0.015 * k;

  // Grid.
  auto t0 = Clock::now();
  ModelGrid grid(2 * 0.01 * k);
  for (size_t i = 0; i < n_models; ++i) grid.Insert(static_cast<uint32_t>(i), centre[i], b[i] * k);
  const double grid_build = Ms(t0);
  t0 = Clock::now();
  size_t grid_hits = 0;
  for (const auto& q : query) {
    if (const auto* c = grid.Candidates(q)) {
      for (uint32_t id : *c) grid_hits += (q - centre[id]).squaredNorm() < std::pow(b[id] * k, 2);
    }
  }
  const double grid_query = Ms(t0);

  // FLANN, built in 90 batches with addPoints.
  std::vector<float> pts(3 * n_models);
  for (size_t i = 0; i < n_models; ++i) {
    for (int d = 0; d < 3; ++d) pts[3 * i + d] = static_cast<float>(centre[i][d]);
  }
  t0 = Clock::now();
  const size_t batch = n_models / 90;
  flann::Matrix<float> first(pts.data(), batch, 3);
  flann::Index<flann::L2<float>> index(first, flann::KDTreeSingleIndexParams(16));
  index.buildIndex();
  for (size_t start = batch; start < n_models; start += batch) {
    const size_t count = std::min(batch, n_models - start);
    index.addPoints(flann::Matrix<float>(pts.data() + 3 * start, count, 3));
  }
  const double flann_build = Ms(t0);
  std::vector<float> qs(3 * n_queries);
  for (size_t i = 0; i < n_queries; ++i) {
    for (int d = 0; d < 3; ++d) qs[3 * i + d] = static_cast<float>(query[i][d]);
  }
  t0 = Clock::now();
  std::vector<std::vector<size_t>> idx;
  std::vector<std::vector<float>> dist;
  flann::SearchParams sp;
  sp.cores = 1;
  index.radiusSearch(flann::Matrix<float>(qs.data(), n_queries, 3), idx, dist,
                     static_cast<float>(support_max * support_max), sp);
  size_t flann_hits = 0;
  for (size_t i = 0; i < n_queries; ++i) {
    for (size_t id : idx[i])
      flann_hits += (query[i] - centre[id]).squaredNorm() < std::pow(b[id] * k, 2);
  }
  const double flann_query = Ms(t0);
  if (grid_hits != flann_hits) {
    std::fprintf(stderr, "index_bench: grid found %zu neighbours, FLANN %zu\n", grid_hits,
                 flann_hits);
    return 1;
  }
  std::printf(
      "neighbour index: %zu models, %zu queries (one thread each), %zu neighbours found by both\n",
      n_models, n_queries, grid_hits);
  std::printf("  hashed grid   build %8.1f ms   query %8.1f ms  (%.0f ns/query)  %.1f MB\n",
              grid_build, grid_query, 1e6 * grid_query / n_queries, grid.MemoryBytes() / 1e6);
  std::printf("  FLANN kd-tree build %8.1f ms   query %8.1f ms  (%.0f ns/query)\n", flann_build,
              flann_query, 1e6 * flann_query / n_queries);
  std::printf("  ratio FLANN / grid: build %.2f, query %.2f\n", flann_build / grid_build,
              flann_query / grid_query);
  return 0;
}
