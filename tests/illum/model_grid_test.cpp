// ModelGrid against a brute-force answer: every model whose support box holds a point is among
// the point's candidates, through the table's growth.
#include "lib/illum/model_grid.h"

#include <algorithm>
#include <cmath>
#include <random>

#include <gtest/gtest.h>

namespace relume::illum {
namespace {

struct Disc {
  Eigen::Vector3d c, n;
  double r, d;
  // The box InsertDisc enters: c -+ r sqrt(1 - n_i^2) + d |n_i| per axis.
  bool BoxHolds(const Eigen::Vector3d& x) const {
    for (int i = 0; i < 3; ++i) {
      const double e = r * std::sqrt(std::max(0.0, 1.0 - n[i] * n[i])) + d * std::abs(n[i]);
      if (x[i] < c[i] - e || x[i] > c[i] + e) return false;
    }
    return true;
  }
};

TEST(ModelGrid, CandidatesHoldEveryModelWhoseSupportHoldsThePointThroughGrowth) {
  const double cell_m = 0.03;
  ModelGrid grid(cell_m);
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> U(-1, 1);
  std::vector<Disc> discs;
  // A pointer taken early must stay valid, and show what later insertions add to its cell.
  const Eigen::Vector3d probe(0.001, 0.002, 0.003);
  grid.InsertDisc(0, probe, Eigen::Vector3d::UnitZ(), 0.001, 0.0005, true);
  discs.push_back({probe, Eigen::Vector3d::UnitZ(), 0.001, 0.0005});
  const std::vector<uint32_t>* early = grid.Candidates(probe);
  ASSERT_NE(early, nullptr);
  // Enough models over a 2 m cube for several thousand cells: the table (1024 slots at first)
  // doubles several times.
  for (uint32_t id = 1; id < 20000; ++id) {
    const Eigen::Vector3d c(U(rng), U(rng), U(rng));
    const Eigen::Vector3d n = Eigen::Vector3d(U(rng), U(rng), U(rng)).normalized();
    const double r = 0.005 + 0.02 * (U(rng) + 1), d = 0.3 * r;
    grid.InsertDisc(id, c, n, r, d, true);
    discs.push_back({c, n, r, d});
  }
  grid.InsertDisc(20000, probe, Eigen::Vector3d::UnitX(), 0.002, 0.001, true);
  discs.push_back({probe, Eigen::Vector3d::UnitX(), 0.002, 0.001});
  EXPECT_GT(grid.cells(), 8000u);
  EXPECT_EQ(grid.Candidates(probe), early);
  EXPECT_EQ(early->back(), 20000u);
  // Re-inserting a listed model adds nothing.
  const size_t entries = grid.entries();
  grid.InsertDisc(20000, probe, Eigen::Vector3d::UnitX(), 0.002, 0.001);
  EXPECT_EQ(grid.entries(), entries);

  const ModelGrid copy(grid);
  int checked = 0;
  for (int q = 0; q < 3000; ++q) {
    const Eigen::Vector3d x(U(rng), U(rng), U(rng));
    const std::vector<uint32_t>* cand = grid.Candidates(x);
    const std::vector<uint32_t>* copied = copy.Candidates(x);
    ASSERT_EQ(cand == nullptr, copied == nullptr);
    if (cand) {
      EXPECT_EQ(*cand, *copied);
      std::vector<uint32_t> sorted = *cand;
      std::sort(sorted.begin(), sorted.end());
      EXPECT_EQ(std::adjacent_find(sorted.begin(), sorted.end()), sorted.end()) << "duplicate";
    }
    for (uint32_t id = 0; id < discs.size(); ++id) {
      if (!discs[id].BoxHolds(x)) continue;
      ++checked;
      ASSERT_NE(cand, nullptr) << "query " << q;
      EXPECT_NE(std::find(cand->begin(), cand->end(), id), cand->end())
          << "query " << q << " misses model " << id;
    }
  }
  EXPECT_GT(checked, 100);  // the queries did land in supports
}

// With unit cells a cell index is the floor of the coordinate, clamped far beyond any room.
// A cell is known by 32 bits of its hash, so among the 65^3 cells of one model's box some
// share a list (about four pairs): the model is listed there once all the same, never learned
// twice from one sample.
TEST(ModelGrid, CellsThatShareAListListAModelOnce) {
  ModelGrid grid(1.0);
  // A fresh insertion (as models are created) skips the scan for a listing already made.
  grid.InsertDisc(7, Eigen::Vector3d(0.5, 0.5, 0.5), Eigen::Vector3d::UnitZ(), 32.0, 32.0,
                  /*fresh=*/true);
  size_t cells = 0;
  for (int ix = -32; ix <= 32; ++ix) {
    for (int iy = -32; iy <= 32; ++iy) {
      for (int iz = -32; iz <= 32; ++iz) {
        const auto* list = grid.Candidates(Eigen::Vector3d(ix + 0.5, iy + 0.5, iz + 0.5));
        ASSERT_NE(list, nullptr);
        ASSERT_EQ(std::count(list->begin(), list->end(), 7u), 1) << ix << " " << iy << " " << iz;
        ++cells;
      }
    }
  }
  EXPECT_EQ(cells, 65u * 65 * 65);
  EXPECT_LT(grid.cells(), cells) << "no two cells shared a list: the test proves nothing";
}

TEST(ModelGrid, UnitCellsIndexByTheFloorOfEachCoordinate) {
  const ModelGrid grid(1.0);
  const double values[] = {0.0,  -0.0, 0.5,    -0.5,    1.0,      -1.0,    2.999999,
                           -3.0, -3.5, 1e-300, -1e-300, 123456.7, -9876.25};
  for (double v : values) {
    const ModelGrid::Cell c = grid.CellOf(Eigen::Vector3d(v, -v, 2 * v));
    EXPECT_EQ(c.ix, static_cast<int64_t>(std::floor(v))) << v;
    EXPECT_EQ(c.iy, static_cast<int64_t>(std::floor(-v))) << v;
    EXPECT_EQ(c.iz, static_cast<int64_t>(std::floor(2 * v))) << v;
  }
  const ModelGrid::Cell far = grid.CellOf(Eigen::Vector3d(1e300, -1e300, std::nan("")));
  EXPECT_EQ(far.ix, int64_t{4000000000000000});
  EXPECT_EQ(far.iy, int64_t{-4000000000000000});
  EXPECT_EQ(far.iz, int64_t{-4000000000000000}) << "NaN lands in the lowest cell";
}

// A point on the face of a model's box, where the face lies on a cell boundary or an ulp from
// it, is found: the point's cell and the box's cells are rounded alike.
TEST(ModelGrid, PointsOnABoxFaceAtACellBoundaryAreFound) {
  const double cell_m = 0.1;  // not a power of two: x / cell and x * (1 / cell) round apart
  ModelGrid grid(cell_m);
  std::vector<std::pair<Eigen::Vector3d, double>> boxes;  // centre, half width
  uint32_t id = 0;
  for (int k = -40; k <= 40; ++k) {
    for (int dir : {-1, 0, 1}) {
      const double face = std::nextafter(k * cell_m, dir * 1e9);
      const double r = 0.013;
      // Boxes with their upper or their lower face there.
      for (double c : {face - r, face + r}) {
        const Eigen::Vector3d centre(c, 0.5, -0.5);
        grid.Insert(id++, centre, r);
        boxes.push_back({centre, r});
      }
    }
  }
  for (uint32_t m = 0; m < boxes.size(); ++m) {
    const auto& [centre, r] = boxes[m];
    // The faces as InsertBox computes them.
    for (double x : {centre.x() - r, centre.x() + r}) {
      const std::vector<uint32_t>* cand = grid.Candidates(Eigen::Vector3d(x, 0.5, -0.5));
      ASSERT_NE(cand, nullptr) << "model " << m;
      EXPECT_NE(std::find(cand->begin(), cand->end(), m), cand->end())
          << "model " << m << " at x = " << x;
    }
  }
}

// Renumbering (a prune's removals without a rebuild) against the lists it started from: each
// cell keeps the survivors of its list, in order, under their new ids, and nothing else.
TEST(ModelGrid, RenumberingDropsTheRemovedAndMapsTheRest) {
  ModelGrid grid(0.05);
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> pos(-0.3, 0.3), rad(0.005, 0.04);
  const uint32_t models = 600;
  for (uint32_t id = 0; id < models; ++id) {
    grid.Insert(id, Eigen::Vector3d(pos(rng), pos(rng), pos(rng)), rad(rng));
  }
  std::vector<uint32_t> new_id(models);
  uint32_t next = 0;
  for (uint32_t id = 0; id < models; ++id) {
    new_id[id] = id % 3 == 1 || id % 7 == 0 ? ModelGrid::kRemoved : next++;
  }
  std::vector<Eigen::Vector3d> probes;
  std::vector<std::vector<uint32_t>> expected;
  for (int k = 0; k < 2000; ++k) {
    const Eigen::Vector3d x(pos(rng), pos(rng), pos(rng));
    const std::vector<uint32_t>* cand = grid.Candidates(x);
    if (!cand) continue;
    probes.push_back(x);
    expected.emplace_back();
    for (uint32_t id : *cand) {
      if (new_id[id] != ModelGrid::kRemoved) expected.back().push_back(new_id[id]);
    }
  }
  ASSERT_GT(probes.size(), 500u);
  const size_t cells = grid.cells(), before = grid.entries();
  grid.Renumber(new_id);
  EXPECT_LT(grid.entries(), before);
  EXPECT_EQ(grid.cells(), cells) << "cells stay, for models to come";
  for (size_t k = 0; k < probes.size(); ++k) {
    const std::vector<uint32_t>* cand = grid.Candidates(probes[k]);
    ASSERT_NE(cand, nullptr);
    EXPECT_EQ(*cand, expected[k]) << "probe " << k;
  }
  // A list emptied of every model is empty, not gone; renumbering to nothing empties them all.
  grid.Renumber(std::vector<uint32_t>(next, ModelGrid::kRemoved));
  EXPECT_EQ(grid.entries(), 0u);
  for (const Eigen::Vector3d& x : probes) {
    const std::vector<uint32_t>* cand = grid.Candidates(x);
    ASSERT_NE(cand, nullptr);
    EXPECT_TRUE(cand->empty());
  }
}

}  // namespace
}  // namespace relume::illum
