// ReachKey's float tests against LocalModel::Weight, the exact definition they stand in for.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "lib/illum/illumination_field.h"
#include "lib/illum/illumination_learner.h"
#include "lib/illum/reach_key.h"
#include "tests/illum/synthetic.h"

namespace relume::illum {
namespace {

// A direction uniform on the sphere (rejection from the cube).
Eigen::Vector3d RandomUnit(std::mt19937& rng) {
  std::uniform_real_distribution<double> U(-1, 1);
  Eigen::Vector3d v;
  do v = {U(rng), U(rng), U(rng)};
  while (v.norm() < 0.1 || v.norm() > 1);
  return v.normalized();
}

// Random models and samples around them, a room's size from the origin: every sample whose
// exact weight exceeds eps must pass the reach test (it is conservative), and the float weight
// test must agree with the exact one except within a hair of one of its thresholds.
TEST(ReachKey, AgreesWithTheExactWeightAwayFromItsThresholds) {
  const WeightGate gate;
  const double eps = 0.1, search_radius_m = 0.2;
  const ReachTest test(gate, eps);
  const double cos_gate = std::cos(gate.max_normal_angle_deg * M_PI / 180.0);
  const Eigen::Vector3d origin(1.3, -0.4, 2.2);
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> U(-1, 1);
  auto unit = [&] { return RandomUnit(rng); };
  int exceeding = 0, disagreeing = 0, near_threshold = 0;
  for (int trial = 0; trial < 200000; ++trial) {
    const Eigen::Vector3d c = origin + 3.0 * Eigen::Vector3d(U(rng), U(rng), U(rng));
    const double b = 0.002 + 0.01 * (U(rng) + 1);
    const LocalModel m = MakeModel(c, unit().cast<float>(), b, RlsParams{});
    // Samples over about 1.5 times the model's reach in its plane and 1.6 times its plane
    // gate across it, normals up to about 40 degrees from its own.
    const Eigen::Vector3d x =
        (c + 3 * b * (U(rng) * m.t_u.cast<double>() + U(rng) * m.t_v().cast<double>()) +
         0.8 * b * U(rng) * m.N_c.cast<double>())
            .cast<float>()
            .cast<double>();
    const Eigen::Vector3f n = (m.N_c.cast<double>() + 0.4 * Eigen::Vector3d(U(rng), U(rng), U(rng)))
                                  .normalized()
                                  .cast<float>();
    const ReachKey k = test.Key(m, origin, search_radius_m);
    const Eigen::Vector3f x_rel = (x - origin).cast<float>();
    Eigen::Vector2d xbar;
    const bool exact = m.Weight(x, n, gate, cos_gate, &xbar) > eps;
    if (exact) {
      ++exceeding;
      EXPECT_TRUE(test.MayReach(k, x_rel)) << trial;
    }
    if (exact == test.Exceeds(k, x_rel, n)) continue;
    ++disagreeing;
    // How close the sample is to each of the weight's thresholds, relatively.
    const double nd = m.N_c.cast<double>().dot(n.cast<double>());
    const double pd = m.N_c.cast<double>().dot(x - m.x_c);
    const double bd = m.b;
    const double t = xbar.squaredNorm() / (2 * std::log(1 / eps) * bd * bd);
    const bool close = std::abs(nd - cos_gate) < 1e-5 ||
                       std::abs(std::abs(pd) - gate.plane_distance_bandwidths * bd) < 1e-5 * bd ||
                       std::abs(t - 1) < 1e-5;
    near_threshold += close;
    EXPECT_TRUE(close) << "trial " << trial << ": nd " << nd << " pd/b " << pd / bd << " t " << t;
  }
  EXPECT_GT(exceeding, 20000);  // the workload does probe both sides
  EXPECT_LT(disagreeing, 200);
  std::printf(
      "%d of 200000 samples exceed eps; the float test disagrees on %d (%d of them within "
      "1e-5 of a threshold)\n",
      exceeding, disagreeing, near_threshold);
}

// Queries on a room-sized plane learned from noisy samples with curved, textured light.
struct PlaneQueries {
  std::vector<Eigen::Vector3d> x;
  std::vector<Eigen::Vector3f> n;
};

std::shared_ptr<const IlluminationField> LearnPlane(const LearnerParams& params, PlaneQueries* q) {
  IlluminationLearner l(params);
  std::mt19937 rng(21);
  for (int f = 0; f < 4; ++f) {
    l.LearnFrame(test::PlaneSamples(
                     Eigen::Vector3d(3.0, -2.0, 1.2), Eigen::Vector3d(0.6, 0.8, 0),
                     Eigen::Vector3d(0, 0, 1), 0.3, 0.004,
                     [](double u, double v) {
                       return Eigen::Vector3f::Constant(
                           static_cast<float>(0.4 + 0.3 * std::sin(30 * u) * std::cos(20 * v)));
                     },
                     0.01, rng)
                     .Batch());
  }
  const Eigen::Vector3d origin(3.0, -2.0, 1.2), e_u(0.6, 0.8, 0), e_v(0, 0, 1);
  const Eigen::Vector3f normal = e_u.cross(e_v).normalized().cast<float>();
  std::uniform_real_distribution<double> uv(-0.28, 0.28), off(-0.004, 0.004);
  for (int i = 0; i < 50; ++i) {
    q->x.push_back(origin + uv(rng) * e_u + uv(rng) * e_v + off(rng) * normal.cast<double>());
    q->n.push_back((normal + Eigen::Vector3f::Constant(0.1f * static_cast<float>(off(rng)) * 100))
                       .normalized());
  }
  return l.Snapshot();
}

// A learner's snapshot tests candidates against the learner's own keys, with no keys of its own
// to build: each query blends exactly the models that weigh more than query_eps there, found by
// weighing every model of the field (the sums agree to rounding: the orders differ).
TEST(ReachKey, ASnapshotFindsThroughTheLearnersKeysEveryModelThatWeighs) {
  PlaneQueries q;
  const auto field = LearnPlane(LearnerParams{}, &q);
  ASSERT_GT(field->models(), 1000u);
  EXPECT_TRUE(field->keyed());
  const QueryParams& p = field->params();
  const double cos_gate = std::cos(p.gate.max_normal_angle_deg * M_PI / 180.0);
  int answered = 0;
  for (size_t i = 0; i < q.x.size(); ++i) {
    size_t found = 0;
    Eigen::Vector3d acc = Eigen::Vector3d::Zero();
    const double W = field->ForEachModelAt(q.x[i], q.n[i], [&](const LocalModel& m, double w) {
      ++found;
      acc += w * m.Predict(m.Tangent(q.x[i]));
    });
    size_t all = 0;
    double W_all = 0;
    Eigen::Vector3d acc_all = Eigen::Vector3d::Zero();
    for (size_t id = 0; id < field->models(); ++id) {
      const LocalModel& m = field->model(id);
      const double w = m.Weight(q.x[i], q.n[i], p.gate, cos_gate);
      if (w <= p.query_eps) continue;
      ++all;
      W_all += w;
      acc_all += w * m.Predict(m.Tangent(q.x[i]));
    }
    EXPECT_EQ(found, all) << i;
    EXPECT_NEAR(W, W_all, 1e-12 * W_all) << i;
    EXPECT_LT((acc - acc_all).norm(), 1e-12 * acc_all.norm() + 1e-15) << i;
    answered += all > 0;
  }
  EXPECT_GT(answered, 40);
}

// Keys bound one weight: a field that blends down to another query_eps cannot use the learner's,
// answers from the records alone until it is prepared for many queries, and then through keys it
// builds at its own query_eps: every answer, the sum of weights included, is the same to the bit
// either way.
TEST(ReachKey, AFieldOfAnotherQueryEpsBuildsItsOwnKeysToTheSameAnswers) {
  LearnerParams params;
  params.query_eps = 0.05;
  PlaneQueries q;
  const auto field = LearnPlane(params, &q);
  ASSERT_GT(field->models(), 1000u);
  EXPECT_FALSE(field->keyed());
  std::vector<Eigen::Vector3d> direct(q.x.size()), keyed(q.x.size());
  std::vector<double> w_direct(q.x.size()), w_keyed(q.x.size());
  for (size_t i = 0; i < q.x.size(); ++i) w_direct[i] = field->QueryD(q.x[i], q.n[i], &direct[i]);
  field->PrepareForQueries();
  EXPECT_TRUE(field->keyed());
  for (size_t i = 0; i < q.x.size(); ++i) w_keyed[i] = field->QueryD(q.x[i], q.n[i], &keyed[i]);
  int answered = 0;
  for (size_t i = 0; i < q.x.size(); ++i) {
    EXPECT_EQ(w_direct[i], w_keyed[i]) << i;
    if (w_direct[i] > 0) {
      ++answered;
      EXPECT_EQ(direct[i], keyed[i]) << i;
    }
  }
  EXPECT_GT(answered, 40);
}

// The AVX2 neighbour test, eight candidates at a time, against the one-at-a-time definition:
// the same pairs in the same order, on lists of every length round the vector width, with
// samples on each threshold exactly (the reach, both faces of the plane gate, the normal gate),
// within a few ulps of the weight's, and keys that are NaN.
TEST(ReachKey, EightCandidatesAtATimeGiveTheOneAtATimePairs) {
  const ExceedingPairsFn wide = ExceedingPairsAvx2();
  if (!wide) GTEST_SKIP() << "this CPU has no AVX2";
  const WeightGate gate;
  const ReachTest base(gate, 0.1);
  const Eigen::Vector3d origin(0.7, 1.1, -0.3);
  std::mt19937 rng(8);
  std::uniform_real_distribution<double> U(-1, 1);
  auto unit = [&] { return RandomUnit(rng); };
  // A cluster of keys, so that a sample reaches some of any list of them.
  std::vector<ReachKey> keys;
  for (int m = 0; m < 400; ++m) {
    const Eigen::Vector3d c = origin + 0.02 * Eigen::Vector3d(U(rng), U(rng), U(rng));
    const Eigen::Vector3f n = (Eigen::Vector3d::UnitZ() + 0.5 * unit()).normalized().cast<float>();
    keys.push_back(
        base.Key(MakeModel(c, n, 0.003 + 0.004 * (U(rng) + 1), RlsParams{}), origin, 0.2));
  }
  keys[7].x = std::nanf("");
  keys[8].b = std::nanf("");
  const size_t on_faces = keys.size();
  keys.resize(keys.size() + 5);  // rewritten per trial to sit on a threshold
  const size_t lengths[] = {0, 1, 2, 7, 8, 9, 15, 16, 17, 40, 63, 64, 65, 130};
  std::vector<ReachPair> one(200), eight(200);
  size_t pairs = 0, cases = 0;
  for (int trial = 0; trial < 20000; ++trial) {
    ReachTest test = base;
    const Eigen::Vector3f x_rel =
        (0.02 * Eigen::Vector3d(U(rng), U(rng), U(rng)).cast<float>()).eval();
    const Eigen::Vector3f n = (Eigen::Vector3d::UnitZ() + 0.6 * unit()).normalized().cast<float>();
    // On the reach: reach2 is the sample's own squared distance, which MayReach admits.
    ReachKey& on_reach = keys[on_faces];
    on_reach = keys[trial % 400];
    {
      const float dx = on_reach.x - x_rel.x(), dy = on_reach.y - x_rel.y(),
                  dz = on_reach.z - x_rel.z();
      on_reach.reach2 = dx * dx + dy * dy + dz * dz;
    }
    // On the plane gate, above and below: b = |pd| / 0.5 exactly, so that h = |pd|.
    for (int side = 0; side < 2; ++side) {
      ReachKey& k = keys[on_faces + 1 + side];
      k = keys[(trial + 1 + side) % 400];
      const float dx = k.x - x_rel.x(), dy = k.y - x_rel.y(), dz = k.z - x_rel.z();
      const float pd = k.nx * dx + k.ny * dy + k.nz * dz;
      k.b = 2 * std::abs(pd);
      k.reach2 = 1;
    }
    // On the normal gate: the test's threshold is this key's own cosine.
    ReachKey& on_normal = keys[on_faces + 3];
    on_normal = keys[(trial + 3) % 400];
    on_normal.reach2 = 1;
    on_normal.b = 0.05f;
    if (trial % 2 == 0) {
      test.cos_gate = on_normal.nx * n.x() + on_normal.ny * n.y() + on_normal.nz * n.z();
    }
    // On the weight's threshold: the test's 2 ln(1/eps) within a few ulps of where this key's
    // (d2 - pd^2) < 2 ln(1/eps) b b turns, so that rounding in another order would show.
    ReachKey& on_weight = keys[on_faces + 4];
    on_weight = keys[(trial + 4) % 400];
    on_weight.reach2 = 1;
    if (trial % 2 == 1) {
      const float dx = on_weight.x - x_rel.x(), dy = on_weight.y - x_rel.y(),
                  dz = on_weight.z - x_rel.z();
      const float pd = on_weight.nx * dx + on_weight.ny * dy + on_weight.nz * dz;
      on_weight.b = 4 * std::abs(pd) + 1e-4f;  // inside the plane gate
      float t = (dx * dx + dy * dy + dz * dz - pd * pd) / on_weight.b / on_weight.b;
      for (int step = trial % 7 - 3; step != 0; step += step > 0 ? -1 : 1) {
        t = std::nextafter(t, step > 0 ? 1e9f : 0.0f);
      }
      test.two_ln_inv_eps = t;
    }
    const size_t count = lengths[trial % std::size(lengths)];
    std::vector<uint32_t> ids(count);
    for (size_t k = 0; k < count; ++k) {
      ids[k] = static_cast<uint32_t>(k % 5 == 0 ? on_faces + (trial + k) % 5
                                                : std::uniform_int_distribution<>(0, 399)(rng));
    }
    const uint32_t sample = static_cast<uint32_t>(trial);
    const ReachKey* chunk = keys.data();  // fewer than KeyTable::kChunk: one chunk
    const KeyTable table{&chunk};
    const size_t a = ExceedingPairs(ids.data(), count, table, test, x_rel, n, sample, one.data());
    // Without lanes, then with lanes twice: transposed by the first call, reused by the second.
    ReachLanes lanes;
    for (ReachLanes* l : {static_cast<ReachLanes*>(nullptr), &lanes, &lanes}) {
      const size_t b = wide(ids.data(), count, table, test, x_rel, n, sample, eight.data(), l);
      ASSERT_EQ(a, b) << "trial " << trial << ", " << count << " candidates";
      for (size_t k = 0; k < a; ++k) {
        ASSERT_EQ(one[k].model, eight[k].model) << "trial " << trial << ", pair " << k;
        ASSERT_EQ(one[k].sample, eight[k].sample) << "trial " << trial << ", pair " << k;
      }
    }
    // Another list after it: the lanes are transposed anew.
    const std::vector<uint32_t> other(ids.rbegin(), ids.rend());
    const size_t c = ExceedingPairs(other.data(), count, table, test, x_rel, n, sample, one.data());
    ASSERT_EQ(c, wide(other.data(), count, table, test, x_rel, n, sample, eight.data(), &lanes));
    for (size_t k = 0; k < c; ++k) ASSERT_EQ(one[k].model, eight[k].model) << "trial " << trial;
    pairs += a;
    cases += count > 0;
  }
  // The thresholds were met on both sides: exactly-on samples pass (<=, >=) and some fail.
  EXPECT_GT(pairs, 20000u);
  EXPECT_GT(cases, 18000u);
}

}  // namespace
}  // namespace relume::illum
