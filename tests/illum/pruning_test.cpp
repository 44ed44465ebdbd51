// Pruning under a memory budget: the removal costs against a brute-force answer (the field's
// error re-measured with each model taken out), and the budget held over a scan of new surface.
#include "lib/illum/model_pruning.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <random>

#include <gtest/gtest.h>

#include "lib/illum/illumination_learner.h"
#include "tests/illum/synthetic.h"

namespace relume::illum {
namespace {

const Eigen::Vector3d kX = Eigen::Vector3d::UnitX(), kY = Eigen::Vector3d::UnitY();

// Flat on u < 0, stripes of 3 cm on u > 0.
double Truth(double u, double v) {
  return u < 0 ? 0.4 : 0.4 + 0.3 * std::sin(2 * M_PI * u / 0.03) + 0.0 * v;
}

IlluminationLearner Learned(const LearnerParams& p = {}) {
  IlluminationLearner l(p);
  std::mt19937 rng(7);
  for (int frame = 0; frame < 8; ++frame) {
    l.LearnFrame(test::PlaneSamples(
                     Eigen::Vector3d::Zero(), kX, kY, 0.1, 0.004,
                     [](double u, double v) {
                       return Eigen::Vector3f::Constant(static_cast<float>(Truth(u, v)));
                     },
                     0.005, rng)
                     .Batch());
  }
  return l;
}

std::vector<LocalModel> All(const IlluminationLearner& l) {
  std::vector<LocalModel> out;
  for (size_t i = 0; i < l.models(); ++i) out.push_back(l.model(i));
  return out;
}

// The learner's models with their keys, as the learner makes them.
ModelStore StoreOf(const IlluminationLearner& l) {
  const LearnerParams& p = l.params();
  const ReachTest reach(p.gate, p.eps);
  ModelStore store;
  for (size_t i = 0; i < l.models(); ++i) {
    store.Add(l.model(i), reach.Key(l.model(i), l.key_origin(), p.search_radius_m));
  }
  return store;
}

// Squared error of the field against Truth over a fine grid round x (a hole counts the truth).
double LocalError(const IlluminationLearner& l, const Eigen::Vector3d& x, double half) {
  double sq = 0;
  for (double du = -half; du <= half; du += half / 6) {
    for (double dv = -half; dv <= half; dv += half / 6) {
      const Eigen::Vector3d p = x + Eigen::Vector3d(du, dv, 0);
      Eigen::Vector3d L = Eigen::Vector3d::Zero();
      l.Query(p, Eigen::Vector3f::UnitZ(), &L);
      sq += std::pow(L.x() - Truth(p.x(), p.y()), 2);
    }
  }
  return sq;
}

TEST(Pruning, CheapestRemovalsRaiseTheMeasuredErrorLeast) {
  IlluminationLearner l = Learned();
  const ModelStore store = StoreOf(l);
  const std::vector<RemovalCost> costs = RemovalCosts(*l.Snapshot());
  ASSERT_EQ(costs.size(), l.models());
  // Brute force on every 4th model: learn nothing, take it out, re-measure round it.
  std::vector<std::pair<double, double>> cost_and_measured;
  const std::vector<LocalModel> all = All(l);
  for (size_t i = 0; i < all.size(); i += 4) {
    const double half = 2.5 * all[i].b;
    IlluminationLearner with(l.params()), without(l.params());
    with.Restore(all, l.grid_cell_m());
    std::vector<LocalModel> rest = all;
    rest.erase(rest.begin() + static_cast<long>(i));
    without.Restore(rest, l.grid_cell_m());
    cost_and_measured.push_back({costs[i].cost, LocalError(without, all[i].x_c, half) -
                                                    LocalError(with, all[i].x_c, half)});
  }
  ASSERT_GE(cost_and_measured.size(), 40u);
  std::sort(cost_and_measured.begin(), cost_and_measured.end());
  const size_t q = cost_and_measured.size() / 4;
  double cheap = 0, dear = 0;
  for (size_t k = 0; k < q; ++k) {
    cheap += cost_and_measured[k].second;
    dear += cost_and_measured[cost_and_measured.size() - 1 - k].second;
  }
  EXPECT_LT(cheap, 0.2 * dear) << "the quarter the costs call cheapest must measure cheapest";
}

// The costs against a brute force in double over every model: Eq. 4 with and without the model
// at its five points. The tile query sums the others in float, so the costs agree to float
// rounding, and the verdicts wherever that rounding cannot decide them.
TEST(Pruning, CostsAreThoseOfEq4WithAndWithoutEachModel) {
  IlluminationLearner l = Learned();
  const LearnerParams& p = l.params();
  const double cos_gate = std::cos(p.gate.max_normal_angle_deg * M_PI / 180);
  const auto costs = RemovalCosts(*l.Snapshot());
  ASSERT_EQ(costs.size(), l.models());
  size_t positive = 0, holes = 0;
  for (size_t i = 0; i < l.models(); ++i) {
    const LocalModel& m = l.model(i);
    const Eigen::Vector3d u = m.t_u.cast<double>() * m.b, v = m.t_v().cast<double>() * m.b;
    double change = 0;
    bool hole = false;
    const Eigen::Vector3d points[] = {m.x_c, m.x_c + u, m.x_c - u, m.x_c + v, m.x_c - v};
    for (const Eigen::Vector3d& q : points) {
      const Eigen::Vector3d x = q.cast<float>().cast<double>();  // as the query is asked
      double W = 0, w_self = 0;
      Eigen::Vector3d S = Eigen::Vector3d::Zero(), S_self = Eigen::Vector3d::Zero();
      for (size_t j = 0; j < l.models(); ++j) {
        const LocalModel& o = l.model(j);
        const double w = o.Weight(x, m.N_c, p.gate, cos_gate);
        if (w <= p.query_eps) continue;
        const Eigen::Vector3d y = w * o.Predict(o.Tangent(x));
        if (j == i) {
          w_self += w, S_self += y;
        } else {
          W += w, S += y;
        }
      }
      const Eigen::Vector3d with =
          W + w_self > 0 ? Eigen::Vector3d((S + S_self) / (W + w_self)) : Eigen::Vector3d::Zero();
      const Eigen::Vector3d without = W > 0 ? Eigen::Vector3d(S / W) : Eigen::Vector3d::Zero();
      change += (with - without).squaredNorm() / 5;
      hole |= !(W > 0);
    }
    const double expected = double{m.b} * m.b * change;
    ASSERT_NEAR(costs[i].cost, expected, 1e-4 * expected + 1e-16) << "model " << i;
    if (hole) {
      ASSERT_FALSE(costs[i].redundant) << "model " << i << " would leave a hole";
    } else if (std::abs(change - m.traces.E) > 1e-4 * m.traces.E) {
      ASSERT_EQ(costs[i].redundant, change <= m.traces.E) << "model " << i;
    }
    positive += costs[i].cost > 0;
    holes += hole;
  }
  EXPECT_GT(positive, l.models() / 2);
  EXPECT_GT(holes, 0u) << "the patch's rim leaves holes";
}

TEST(Pruning, RedundantModelsAreWhereTheLightIsFlat) {
  IlluminationLearner l = Learned();
  const ModelStore store = StoreOf(l);
  const auto costs = RemovalCosts(*l.Snapshot());
  size_t flat = 0, flat_redundant = 0, stripes = 0, stripes_redundant = 0;
  for (size_t i = 0; i < l.models(); ++i) {
    const double u = l.model(i).x_c.x();
    if (std::abs(u) < 0.01 || std::abs(u) > 0.09)
      continue;  // the edges of the patch and of the step
    (u < 0 ? flat : stripes)++;
    (u < 0 ? flat_redundant : stripes_redundant) += costs[i].redundant;
  }
  ASSERT_GT(flat, 50u);
  ASSERT_GT(stripes, 50u);
  EXPECT_GT(static_cast<double>(flat_redundant) / flat,
            2.0 * static_cast<double>(stripes_redundant) / stripes);
}

TEST(Pruning, PickedModelsDoNotCoverEachOther) {
  IlluminationLearner l = Learned();
  const ModelStore store = StoreOf(l);
  const auto& p = l.params();
  const auto costs = RemovalCosts(*l.Snapshot());
  const auto picked = PickRemovals(store, *l.grid(), p.gate, p.query_eps, costs, l.models());
  ASSERT_GT(picked.size(), 10u);
  EXPECT_LT(picked.size(), l.models());
  const double cos_gate = std::cos(p.gate.max_normal_angle_deg * M_PI / 180);
  for (uint32_t a : picked) {
    for (uint32_t b : picked) {
      if (a == b) continue;
      ASSERT_LE(store[b].Weight(store[a].x_c, store[a].N_c, p.gate, cos_gate), p.query_eps)
          << a << " and " << b << " were both picked";
    }
  }
}

// Pruning in place truncates the store: the first models stay, the chunks past them go, and a
// snapshot that shares them keeps every model it had.
TEST(ModelStore, TruncatingKeepsTheFirstModelsAndLeavesSnapshotsAlone) {
  ModelStore store;
  const size_t n = 2 * ModelStore::kChunk + 5;
  for (size_t i = 0; i < n; ++i) {
    LocalModel m;
    m.b = static_cast<float>(i + 1);
    ReachKey k{};
    k.b = m.b;
    store.Add(m, k);
  }
  const auto shared = store.Share();
  const size_t kept = ModelStore::kChunk + 3;
  store.Truncate(kept);
  ASSERT_EQ(store.size(), kept);
  EXPECT_EQ(store.Share().size(), 2u);
  for (size_t i = 0; i < kept; ++i) {
    ASSERT_EQ(store[i].b, static_cast<float>(i + 1));
    ASSERT_EQ(store.key(i).b, static_cast<float>(i + 1));
  }
  // Models added after it continue from the cut, in the chunk the cut left private.
  LocalModel m;
  m.b = -1;
  EXPECT_EQ(store.Add(m, ReachKey{}), kept);
  EXPECT_EQ(store[kept].b, -1.0f);
  ASSERT_EQ(shared.size(), 3u);
  for (size_t c = 0; c < 3; ++c) {
    EXPECT_EQ(shared[c]->records.size(),
              std::min<size_t>(ModelStore::kChunk, n - c * ModelStore::kChunk));
  }
  for (size_t i = 0; i < n; ++i) {
    ASSERT_EQ(shared[i / ModelStore::kChunk]->records[i % ModelStore::kChunk].b,
              static_cast<float>(i + 1))
        << "the snapshot lost model " << i;
  }
  store.Truncate(ModelStore::kChunk);
  EXPECT_EQ(store.size(), ModelStore::kChunk);
  EXPECT_EQ(store.Share().size(), 1u);
}

// PickRemovals sorts only a few times `count` of the cheapest before its walk, and the rest only
// if the walk gets that far: its picks must be those of a walk down a full stable sort, here
// where the walk goes past the sorted few (clusters of models at one spot: a pick locks its
// whole cluster) and where it does not, with ties in the costs.
TEST(Pruning, PicksAreThoseOfAWalkDownAFullSort) {
  LearnerParams p;
  std::vector<LocalModel> models;
  std::mt19937 rng(2);
  std::uniform_real_distribution<double> jitter(-0.001, 0.001);
  for (int cluster = 0; cluster < 100; ++cluster) {
    for (int k = 0; k < 40; ++k) {
      LocalModel m;
      m.x_c = Eigen::Vector3d(0.1 * (cluster % 10) + jitter(rng),
                              0.1 * (cluster / 10) + jitter(rng), 0);
      m.b = 0.01f;
      models.push_back(m);
    }
  }
  IlluminationLearner l(p);
  l.Restore(std::move(models), 0.1);
  const ModelStore store = StoreOf(l);
  const size_t n = l.models();
  std::vector<RemovalCost> costs(n);
  for (size_t i = 0; i < n; ++i) {
    // Millimetre steps of the distance from the centre: cheapest there, many ties.
    costs[i].cost = std::floor(l.model(i).x_c.norm() * 1e3);
  }
  const double cos_gate = std::cos(p.gate.max_normal_angle_deg * M_PI / 180);
  // The walk as specified, and how far down the order it went.
  auto reference = [&](size_t count, size_t* walked) {
    std::vector<uint32_t> order(n);
    std::iota(order.begin(), order.end(), 0u);
    std::stable_sort(order.begin(), order.end(),
                     [&](uint32_t a, uint32_t b) { return costs[a].cost < costs[b].cost; });
    std::vector<uint8_t> locked(n, 0);
    std::vector<uint32_t> picked;
    *walked = 0;
    for (uint32_t id : order) {
      if (picked.size() >= count) break;
      ++*walked;
      if (locked[id]) continue;
      picked.push_back(id);
      locked[id] = 1;
      const LocalModel& m = store[id];
      for (uint32_t o : *l.grid()->Candidates(m.x_c)) {
        if (store[o].Weight(m.x_c, m.N_c, p.gate, cos_gate) > p.query_eps ||
            m.Weight(store[o].x_c, store[o].N_c, p.gate, cos_gate) > p.query_eps)
          locked[o] = 1;
      }
    }
    return picked;
  };
  bool walked_past = false;
  for (size_t count : {size_t{3}, size_t{40}, (n - 1024) / 4 - 1}) {
    size_t walked = 0;
    const std::vector<uint32_t> expected = reference(count, &walked);
    walked_past |= walked > 4 * count + 1024;
    EXPECT_EQ(PickRemovals(store, *l.grid(), p.gate, p.query_eps, costs, count), expected)
        << "count " << count << ", walked " << walked << " of " << n;
  }
  EXPECT_TRUE(walked_past) << "no walk went past the sorted few";
}

// The models kept after removing `picked`, with their absorbers grown, in id order.
std::vector<LocalModel> RemoveAndAbsorb(const ModelStore& store, const ModelGrid& grid,
                                        const WeightGate& gate, double query_eps, double b_cap,
                                        const std::vector<uint32_t>& picked,
                                        size_t* absorbed = nullptr) {
  const std::vector<Absorption> grown =
      Absorptions(store, grid, gate, query_eps, b_cap, picked, absorbed);
  std::vector<uint8_t> removed(store.size(), 0);
  for (uint32_t id : picked) removed[id] = 1;
  std::vector<LocalModel> kept;
  auto next = grown.begin();
  for (size_t i = 0; i < store.size(); ++i) {
    const bool grows = next != grown.end() && next->id == i;
    if (!removed[i]) {
      kept.push_back(store[i]);
      if (grows) kept.back().b = next->b;
    }
    next += grows;
  }
  return kept;
}

// Coverage of u < 0 (the flat half) by a learner restored from these models.
double FlatCoverage(const LearnerParams& p, std::vector<LocalModel> models, double cell_m) {
  IlluminationLearner l(p);
  l.Restore(std::move(models), cell_m);
  int n = 0, covered = 0;
  for (double u = -0.09; u <= -0.01; u += 0.002) {
    for (double v = -0.09; v <= 0.09; v += 0.002) {
      Eigen::Vector3d L;
      ++n;
      covered += l.Query(Eigen::Vector3d(u, v, 0), Eigen::Vector3f::UnitZ(), &L);
    }
  }
  return static_cast<double>(covered) / n;
}

TEST(Pruning, AbsorbingNeighboursGrowSoThatRemovalsLeaveNoHole) {
  IlluminationLearner l = Learned();
  const ModelStore store = StoreOf(l);
  const auto& p = l.params();
  const auto costs = RemovalCosts(*l.Snapshot());
  const auto picked = PickRemovals(store, *l.grid(), p.gate, p.query_eps, costs, l.models() / 4);
  ASSERT_GT(picked.size(), l.models() / 8);
  size_t absorbed = 0;
  const auto grown =
      RemoveAndAbsorb(store, *l.grid(), p.gate, p.query_eps, p.bandwidth.b_max, picked, &absorbed);
  EXPECT_EQ(grown.size(), l.models() - picked.size());
  EXPECT_GT(absorbed, picked.size() * 9 / 10);
  const auto shrunk = RemoveAndAbsorb(store, *l.grid(), p.gate, p.query_eps, 0.0, picked);
  const double before = FlatCoverage(p, All(l), l.grid_cell_m());
  ASSERT_GT(before, 0.99);
  EXPECT_GT(FlatCoverage(p, grown, l.grid_cell_m()), 0.99);
  EXPECT_LT(FlatCoverage(p, shrunk, l.grid_cell_m()), 0.98) << "without growth, holes";
}

TEST(MemoryBudget, IsNeverExceededWhileNewSurfaceKeepsComing) {
  LearnerParams p;
  p.memory_budget_mb = 0.8;
  p.slice_samples = 1000;  // each frame in five slices
  IlluminationLearner l(p);
  std::mt19937 rng(9);
  size_t pruned = 0, waited = 0, prunes = 0, rounds = 0;
  for (int frame = 0; frame < 40; ++frame) {
    // A new patch every other frame, each seen twice.
    const Eigen::Vector3d origin(0.5 * (frame / 2), 0, 0);
    const LearnStats st = l.LearnFrame(
        test::PlaneSamples(
            origin, kX, kY, 0.1, 0.003,
            [](double u, double) { return Eigen::Vector3f::Constant(0.3f + float(u)); }, 0.005, rng)
            .Batch());
    ASSERT_LE(l.MemoryBytes(), 0.8e6) << "frame " << frame;
    ASSERT_LE(l.PeakMemoryBytes(), 0.8e6) << "frame " << frame;
    pruned += st.pruned_redundant + st.pruned_for_budget;
    waited += st.orphans_over_budget;
    prunes += st.prunes;
    rounds += st.prune_rounds;
  }
  EXPECT_GT(pruned, 1000u) << "the budget was reached";
  // Each round is a RemovalCosts over every model: sized by what removals actually free, a
  // prune reaches its target in about one.
  EXPECT_LE(rounds, prunes + prunes / 2) << rounds << " rounds in " << prunes << " prunes";
  // The last patch, scanned twice, is estimated well where it is covered.
  double sq = 0;
  int n = 0, covered = 0;
  for (double u = -0.08; u <= 0.08; u += 0.01) {
    for (double v = -0.08; v <= 0.08; v += 0.01) {
      Eigen::Vector3d L;
      ++n;
      if (!l.Query(Eigen::Vector3d(9.5 + u, v, 0), Eigen::Vector3f::UnitZ(), &L)) continue;
      ++covered;
      sq += std::pow(L.x() - (0.3 + u), 2);
    }
  }
  EXPECT_GT(covered, 0.9 * n);
  EXPECT_LT(std::sqrt(sq / covered), 0.01);
  std::cerr << "pruned " << pruned << " in " << prunes << " prunes of " << rounds
            << " rounds, waited " << waited << ", models " << l.models() << "\n";
}

// Pruning removes models without rebuilding the index (its lists renumbered, the absorbers' keys
// and cells renewed): the field it leaves must be Eq. 4 over the models it keeps, which a brute
// force over every model gives, and must stay so through the frames after.
TEST(MemoryBudget, APrunedFieldIsEq4OverTheModelsLeft) {
  LearnerParams p;
  p.memory_budget_mb = 0.5;
  p.slice_samples = 1000;
  IlluminationLearner l(p);
  std::mt19937 rng(5);
  size_t in_place = 0;  // prunes that kept the index's cells (so renumbered it)
  for (int frame = 0; frame < 30; ++frame) {
    const Eigen::Vector3d origin(0.5 * (frame / 2), 0, 0);
    const double cell = l.grid_cell_m();
    // A snapshot held through the frame (a renderer's) keeps the field it was taken of: pruning
    // writes in place only to what it owns.
    const std::shared_ptr<const IlluminationField> before = l.Snapshot();
    std::vector<Eigen::Vector3d> probes, answers;
    for (double u = -0.5; u <= 0.5 * (frame / 2) + 0.1; u += 0.0123) {
      Eigen::Vector3d L = Eigen::Vector3d::Zero();
      if (before->QueryD(Eigen::Vector3d(u, 0.01, 0), Eigen::Vector3f::UnitZ(), &L) > 0) {
        probes.emplace_back(u, 0.01, 0);
        answers.push_back(L);
      }
    }
    const LearnStats st = l.LearnFrame(test::PlaneSamples(
                                           origin, kX, kY, 0.1, 0.003,
                                           [](double u, double v) {
                                             return Eigen::Vector3f::Constant(
                                                 0.3f + float(u) + 0.1f * std::sin(60 * float(v)));
                                           },
                                           0.005, rng)
                                           .Batch());
    for (size_t k = 0; k < probes.size(); ++k) {
      Eigen::Vector3d L = Eigen::Vector3d::Zero();
      ASSERT_GT(before->QueryD(probes[k], Eigen::Vector3f::UnitZ(), &L), 0);
      ASSERT_EQ(L, answers[k]) << "frame " << frame << ": the held snapshot changed";
    }
    if (st.prunes == 0) continue;
    in_place += l.grid_cell_m() == cell;
    const double cos_gate = std::cos(p.gate.max_normal_angle_deg * M_PI / 180.0);
    const std::shared_ptr<const IlluminationField> field = l.Snapshot();
    int compared = 0;
    for (int k = 0; k < 400; ++k) {
      const Eigen::Vector3d x(0.5 * (frame / 2) + std::uniform_real_distribution<>(-0.1, 0.1)(rng),
                              std::uniform_real_distribution<>(-0.1, 0.1)(rng), 0.0);
      const Eigen::Vector3f n = Eigen::Vector3f::UnitZ();
      double W = 0;
      Eigen::Vector3d S = Eigen::Vector3d::Zero();
      for (size_t i = 0; i < l.models(); ++i) {
        const LocalModel& m = l.model(i);
        const double w = m.Weight(x, n, p.gate, cos_gate);
        if (w <= p.query_eps) continue;
        W += w;
        S += w * m.Predict(m.Tangent(x));
      }
      Eigen::Vector3d L = Eigen::Vector3d::Zero();
      // The snapshot's queries screen candidates by the learner's reach keys.
      ASSERT_TRUE(field->keyed());
      const bool answered = field->QueryD(x, n, &L) > 0;
      ASSERT_EQ(answered, W > 0) << "frame " << frame << " at " << x.transpose();
      if (!answered) continue;
      ++compared;
      EXPECT_LT((L - S / W).norm(), 1e-9) << "frame " << frame << " at " << x.transpose();
    }
    EXPECT_GT(compared, 200) << "frame " << frame;
  }
  EXPECT_GT(in_place, 3u) << "prunes that renumbered the index";
}

// A frame whose (model, sample) pairs would not fit what the budget has left: 64 wide models
// over one spot, so that each sample pairs with all of them and a block's pair buffer (2048
// samples) would need about a megabyte, where the budget leaves 200 kB. The samples that find no
// room wait for a later frame; the learner stays within its budget and learns the rest.
TEST(MemoryBudget, PairsThatWouldOverflowTheBudgetWaitForALaterFrame) {
  std::vector<LocalModel> spot;
  for (int k = 0; k < 64; ++k) {
    spot.push_back(
        MakeModel(Eigen::Vector3d(0.001 * k, 0, 0), Eigen::Vector3f::UnitZ(), 0.05, RlsParams{}));
  }
  LearnerParams p;
  p.slice_samples = 2048;
  IlluminationLearner probe(p);
  const double cell_m = 0.5;
  probe.Restore(spot, cell_m);
  std::mt19937 rng(4);
  const auto frame = test::PlaneSamples(
      Eigen::Vector3d::Zero(), kX, kY, 0.02, 0.001,
      [](double, double) { return Eigen::Vector3f::Constant(0.5f); }, 0.0, rng);
  ASSERT_GE(frame.Batch().count, 1600u);
  p.memory_budget_mb = (static_cast<double>(probe.MemoryBytes()) + 200e3) / 1e6;
  IlluminationLearner l(p);
  l.Restore(spot, cell_m);
  const LearnStats st = l.LearnFrame(frame.Batch());
  EXPECT_LE(l.PeakMemoryBytes(), p.memory_budget_mb * 1e6);
  EXPECT_LE(l.MemoryBytes(), p.memory_budget_mb * 1e6);
  EXPECT_GT(st.deferred_over_budget, 0u);
  EXPECT_GT(st.used, 0u) << "some of the frame is learned";
  EXPECT_EQ(st.used + st.deferred_over_budget, frame.Batch().count);
  EXPECT_GT(st.pairs, 0u);
  std::cerr << st.deferred_over_budget << " samples waited, " << st.used << " were learned ("
            << st.pairs << " pairs)\n";
}

// New surface keeps coming into a budget that cannot hold it at the initial bandwidth: once the
// budget has cost models, new ones start wider, and the whole scan is then estimated better
// than with budget_widen off (holes count as the truth's error). A budget that never costs a
// model widens nothing: the same models as with widening off.
float Smooth(double u) {
  return static_cast<float>(0.4 + 0.2 * std::sin(2 * M_PI * u / 0.3));
}

TEST(MemoryBudget, NewModelsWidenWhenTheBudgetCannotHoldTheSurface) {
  auto scan = [](double budget_mb, double widen) {
    LearnerParams p;
    p.memory_budget_mb = budget_mb;
    p.budget_widen = widen;
    p.slice_samples = 1000;
    IlluminationLearner l(p);
    std::mt19937 rng(9);
    for (int frame = 0; frame < 40; ++frame) {
      const Eigen::Vector3d origin(0.5 * (frame / 2), 0, 0);
      l.LearnFrame(test::PlaneSamples(
                       origin, kX, kY, 0.1, 0.003,
                       [](double u, double) { return Eigen::Vector3f::Constant(Smooth(u)); }, 0.005,
                       rng)
                       .Batch());
    }
    return l;
  };
  auto rms_over_scan = [](const IlluminationLearner& l) {
    double sq = 0;
    int n = 0;
    for (int patch = 0; patch < 20; ++patch) {
      for (double u = -0.08; u <= 0.08; u += 0.01) {
        for (double v = -0.08; v <= 0.08; v += 0.01) {
          const double truth = Smooth(u);
          Eigen::Vector3d L = Eigen::Vector3d::Zero();
          l.Query(Eigen::Vector3d(0.5 * patch + u, v, 0), Eigen::Vector3f::UnitZ(), &L);
          sq += std::pow(L.x() - truth, 2);
          ++n;
        }
      }
    }
    return std::sqrt(sq / n);
  };
  // Budgets that hold the frame's buffers and a twentieth to a seventh of the models the scan
  // makes without one (about 70 to 200 of 1400), measured rather than fixed, so that the test
  // does not move with how the learner counts its memory. At any one budget, which models
  // pruning happens to remove swings the error widely (widening gained 4 % at a tenth and 46 %
  // at 0.09), so the errors are summed over five. Every run stays within its budget.
  const IlluminationLearner roomy = scan(50, 1.25), plain = scan(50, 1.0);
  const IlluminationLearner::Memory need = roomy.MemoryUse();
  double sum_fixed = 0, sum_widened = 0;
  for (const double share : {0.06, 0.08, 0.10, 0.12, 0.14}) {
    const double budget_mb = (static_cast<double>(need.scratch) +
                              share * static_cast<double>(need.records + need.index + need.keys)) /
                             1e6;
    const IlluminationLearner fixed = scan(budget_mb, 1.0), widened = scan(budget_mb, 1.25);
    EXPECT_EQ(fixed.creation_scale(), 1.0) << share;
    EXPECT_GT(widened.creation_scale(), 1.2) << share;
    EXPECT_LE(fixed.PeakMemoryBytes(), budget_mb * 1e6) << share;
    EXPECT_LE(widened.PeakMemoryBytes(), budget_mb * 1e6) << share;
    const double rms_fixed = rms_over_scan(fixed), rms_widened = rms_over_scan(widened);
    sum_fixed += rms_fixed;
    sum_widened += rms_widened;
    std::cerr << "share " << share << ": scan RMS " << rms_fixed << " with budget_widen 1, "
              << rms_widened << " with 1.25 (" << widened.creation_scale() << "x wider at the end; "
              << fixed.models() << " and " << widened.models() << " models)\n";
  }
  EXPECT_LT(sum_widened, 0.8 * sum_fixed) << sum_widened << " against " << sum_fixed;

  EXPECT_EQ(roomy.creation_scale(), 1.0);
  ASSERT_EQ(roomy.models(), plain.models());
  for (size_t i = 0; i < roomy.models(); ++i) ASSERT_EQ(roomy.model(i).b, plain.model(i).b) << i;
}

// A budget the per-frame buffers nearly fill: pruning keeps half of what they leave for models
// (without that rule it removed every model, and the patch read as never seen). A budget smaller
// than the buffers themselves is an error that names the parameter.
TEST(MemoryBudget, BuffersThatFillMostOfTheBudgetLeaveModelsStanding) {
  std::mt19937 rng(13);
  auto patch = [&] {
    return test::PlaneSamples(
        Eigen::Vector3d::Zero(), kX, kY, 0.1, 0.002,
        [](double u, double) { return Eigen::Vector3f::Constant(0.3f + float(u)); }, 0.005, rng);
  };
  LearnerParams p;
  {
    // Under a budget too large to bind, the buffers are those of a budgeted learner (which sets
    // room aside for each frame's new models before creating them).
    LearnerParams roomy = p;
    roomy.memory_budget_mb = 1e6;
    IlluminationLearner probe(roomy);
    // The second frame pairs samples with the first one's models: its buffers are the larger.
    probe.LearnFrame(patch().Batch());
    probe.LearnFrame(patch().Batch());
    // The buffers then take 85 % of the budget, past the 80 % that pruning aims for.
    p.memory_budget_mb = static_cast<double>(probe.MemoryUse().scratch) / 0.85 / 1e6;
  }
  IlluminationLearner l(p);
  for (int frame = 0; frame < 4; ++frame) l.LearnFrame(patch().Batch());
  EXPECT_LE(l.PeakMemoryBytes(), p.memory_budget_mb * 1e6);
  EXPECT_GT(l.models(), 10u);
  Eigen::Vector3d L;
  EXPECT_TRUE(l.Query(Eigen::Vector3d::Zero(), Eigen::Vector3f::UnitZ(), &L));

  LearnerParams tiny;
  tiny.memory_budget_mb = 0.05;
  IlluminationLearner small(tiny);
  try {
    small.LearnFrame(patch().Batch());
    FAIL() << "a budget below the frame's buffers was accepted";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("memory_budget_mb"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace relume::illum
