// The learner on synthetic surfaces with known radiance.
#include "lib/illum/illumination_learner.h"

#include <cmath>
#include <random>

#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include "lib/core/sample_flags.h"
#include "tests/illum/fig6_plane.h"
#include "tests/illum/synthetic.h"

namespace relume::illum {
namespace {

using test::PlaneSamples;
using test::SampleArrays;

const Eigen::Vector3d kX = Eigen::Vector3d::UnitX(), kY = Eigen::Vector3d::UnitY(),
                      kZ = Eigen::Vector3d::UnitZ();

Eigen::Vector3f Grey(double v) {
  return Eigen::Vector3f::Constant(static_cast<float>(v));
}

// RMSE of the estimate against f over a grid on the plane z = 0 (normal +z); coverage too.
struct Score {
  double rmse = 0, coverage = 0;
};
Score Evaluate(const IlluminationLearner& l, double half,
               const std::function<double(double, double)>& f, double step = 0.003) {
  double sq = 0;
  int n = 0, covered = 0;
  for (double u = -half; u <= half; u += step) {
    for (double v = -half; v <= half; v += step) {
      Eigen::Vector3d L;
      ++n;
      if (!l.Query(Eigen::Vector3d(u, v, 0), Eigen::Vector3f::UnitZ(), &L)) continue;
      ++covered;
      sq += std::pow(L.x() - f(u, v), 2);
    }
  }
  return {std::sqrt(sq / std::max(1, covered)), static_cast<double>(covered) / n};
}

TEST(Learner, ConvergesOnALinearPlaneAndCoversIt) {
  IlluminationLearner l;
  std::mt19937 rng(1);
  auto f = [](double u, double v) { return 0.4 + 0.8 * u - 0.5 * v; };
  for (int frame = 0; frame < 10; ++frame) {
    auto s = PlaneSamples(
        Eigen::Vector3d::Zero(), kX, kY, 0.15, 0.004,
        [&](double u, double v) { return Grey(f(u, v)); }, 0.01, rng);
    LearnStats st = l.LearnFrame(s.Batch());
    EXPECT_EQ(st.used, s.x.size());
  }
  Score sc = Evaluate(l, 0.14, f);
  EXPECT_GT(sc.coverage, 0.99);
  EXPECT_LT(sc.rmse, 0.004) << "noise is 0.01 per sample";
  EXPECT_GT(l.models(), 50u);
}

TEST(Learner, CornerDoesNotLeakBetweenWalls) {
  // Wall A (x = 0, normal +x) lit at 1.0; wall B (y = 0, normal +y) dark at 0.0; they meet at the
  // line x = y = 0.
  IlluminationLearner l;
  std::mt19937 rng(2);
  for (int frame = 0; frame < 6; ++frame) {
    SampleArrays s;
    s.camera = Eigen::Vector3d(1.5, 1.5, 0.2);
    for (double a = 0.0005; a < 0.3; a += 0.004) {
      for (double z = 0.0; z < 0.4; z += 0.004) {
        s.Add(Eigen::Vector3d(0, a, z), Eigen::Vector3f::UnitX(), Grey(1.0));
        s.Add(Eigen::Vector3d(a, 0, z), Eigen::Vector3f::UnitY(), Grey(0.0));
      }
    }
    l.LearnFrame(s.Batch());
  }
  for (double a : {0.001, 0.003, 0.006, 0.01, 0.02}) {
    Eigen::Vector3d La, Lb;
    ASSERT_TRUE(l.Query(Eigen::Vector3d(0, a, 0.2), Eigen::Vector3f::UnitX(), &La));
    ASSERT_TRUE(l.Query(Eigen::Vector3d(a, 0, 0.2), Eigen::Vector3f::UnitY(), &Lb));
    EXPECT_NEAR(La.x(), 1.0, 0.02) << a << " m from the corner on the lit wall";
    EXPECT_NEAR(Lb.x(), 0.0, 0.02) << a << " m from the corner on the dark wall";
  }
}

// A plane with a step edge (u = 0) and a fine stripe pattern (v period 2 cm on u < 0).
double Pattern(double u, double v) {
  if (u >= 0) return 0.75;
  return 0.25 + 0.15 * (std::fmod(std::abs(v) + 100.0, 0.02) < 0.01 ? 1.0 : -1.0);
}

// The bandwidth gradient's direction, on one model fed independent samples: a step edge 1 cm from
// the centre must keep b well below where a noisy linear ramp takes it.
double FinalBandwidth(bool step) {
  RlsParams rp;
  BandwidthParams bp;
  LocalModel m = MakeModel(Eigen::Vector3d::Zero(), Eigen::Vector3f::UnitZ(), 0.01, rp);
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> U(-0.05, 0.05);
  std::normal_distribution<double> N(0, 0.01);
  RlsState rls = m.rls.Unpack();
  for (int i = 0; i < 20000; ++i) {
    const double u = U(rng), v = U(rng);
    const double y = (step ? (u > 0.01 ? 0.75 : 0.25) : 0.5 + 2 * u) + N(rng);
    const double w = std::exp(-(u * u + v * v) / (2 * m.b * m.b));
    if (w < 0.1) continue;
    RlsStep st;
    RlsUpdate(&rls, Eigen::Vector3d(1, u, v), Eigen::Vector3d::Constant(y), w, rp, &st);
    UpdateBandwidth(&m, w, u * u + v * v, st.e.squaredNorm(), st.lambda_eff, bp);
  }
  return m.b;
}

TEST(Bandwidth, ShrinksAtAnEdgeAndNotOnARamp) {
  const double edge = FinalBandwidth(true), ramp = FinalBandwidth(false);
  // The data term pulls b down at an edge against the gamma2 b^-4 push up; on a ramp only the
  // push remains.
  EXPECT_LT(edge, 0.8 * ramp) << "the edge must hold b well below the ramp's";
  EXPECT_GE(ramp, 0.01) << "b should not shrink where the linear model fits";
  std::cout << "[ figures  ] b after 20k samples: edge " << edge << " m, ramp " << ramp
            << " m (start 0.01)\n";
}

// The paper's Fig. 6 claim on tests/illum/fig6_plane.h: a step edge and square and sinusoidal
// stripes, 30 noisy frames. Adaptive and constant bandwidth start from the same initial bandwidth
// and so place nearly the same models; adaptive must then be the more accurate, overall, on the
// square stripes (the detail constant bandwidth blurs) and on the flat half (where a wider b
// averages the noise away). The sinusoidal stripes and the edge itself come out equal (within
// 2%: 1.012 and 1.007; bench/bandwidth_bench prints every region), and are not asserted.
TEST(Bandwidth, AdaptiveBeatsConstantAtAMatchedModelCount) {
  LearnerParams p;
  p.initial_bandwidth_px = 1.5;
  const test::Fig6Score adaptive = test::LearnFig6Plane(p, 30, 0.02);
  p.bandwidth.adaptive = false;
  const test::Fig6Score constant = test::LearnFig6Plane(p, 30, 0.02);
  using R = test::Fig6Score;
  ASSERT_NEAR(static_cast<double>(adaptive.models), static_cast<double>(constant.models),
              0.02 * constant.models)
      << "the comparison needs a matched model count";
  EXPECT_GT(adaptive.coverage, 0.99);
  EXPECT_LT(adaptive.rmse[R::kAll], 0.995 * constant.rmse[R::kAll]);
  EXPECT_LT(adaptive.rmse[R::kSquare], 0.99 * constant.rmse[R::kSquare]);
  EXPECT_LT(adaptive.rmse[R::kFlat], 0.9 * constant.rmse[R::kFlat]);
  std::cout << "[ figures  ] " << adaptive.models << " / " << constant.models
            << " models, adaptive / constant rmse:";
  for (int r = 0; r < 5; ++r) {
    std::cout << " " << R::kRegionNames[r] << " " << adaptive.rmse[r] / constant.rmse[r];
  }
  std::cout << "\n";
}

TEST(Learner, FollowsALightChangeThereAndLeavesTheRestAlone) {
  IlluminationLearner l;
  std::mt19937 rng(4);
  auto learn = [&](double left) {
    auto s = PlaneSamples(
        Eigen::Vector3d::Zero(), kX, kY, 0.15, 0.004,
        [&](double u, double) { return Grey(u < 0 ? left : 0.3); }, 0.01, rng);
    l.LearnFrame(s.Batch());
  };
  for (int f = 0; f < 40; ++f) learn(0.3);
  // The lamp over the left half brightens.
  int frames_to_follow = -1;
  for (int f = 1; f <= 30; ++f) {
    learn(0.7);
    Eigen::Vector3d L;
    ASSERT_TRUE(l.Query(Eigen::Vector3d(-0.08, 0.02, 0), Eigen::Vector3f::UnitZ(), &L));
    if (std::abs(L.x() - 0.7) < 0.02) {
      frames_to_follow = f;
      break;
    }
  }
  ASSERT_GT(frames_to_follow, 0) << "did not follow within 30 frames";
  EXPECT_LE(frames_to_follow, 5);
  std::cout << "[ figures  ] followed the change within " << frames_to_follow << " frames\n";
  const Score right = Evaluate(l, 0.12, [](double u, double) { return u < 0.02 ? NAN : 0.3; });
  Eigen::Vector3d L;
  // Away from the boundary by more than a model's reach (a model at u = 0.02 legitimately sees
  // both halves).
  for (double u : {0.06, 0.1}) {
    ASSERT_TRUE(l.Query(Eigen::Vector3d(u, -0.05, 0), Eigen::Vector3f::UnitZ(), &L));
    EXPECT_NEAR(L.x(), 0.3, 0.01) << "the unchanged half moved at u = " << u;
  }
  (void)right;
}

TEST(LearnerStability, FarFromTheOriginAndAtMillimetreScale) {
  for (double scale : {1.0, 1e-3}) {
    for (double offset : {0.0, 1e4}) {
      if (scale < 1 && offset > 0) continue;
      LearnerParams p;
      p.bandwidth.b_min = 1e-6;
      IlluminationLearner l(p);
      std::mt19937 rng(5);
      const Eigen::Vector3d origin(offset, -offset, 0.5 * offset);
      auto f = [&](double u, double v) { return 0.5 + 0.3 * (u + v) / (0.15 * scale); };
      for (int frame = 0; frame < 8; ++frame) {
        auto s = PlaneSamples(
            origin, kX, kY, 0.15 * scale, 0.004 * scale,
            [&](double u, double v) { return Grey(f(u, v)); }, 0.005, rng, 2.0 * scale);
        l.LearnFrame(s.Batch());
      }
      double worst = 0;
      int checked = 0;
      for (double u = -0.1; u <= 0.1; u += 0.02) {
        Eigen::Vector3d L;
        const Eigen::Vector3d x = origin + Eigen::Vector3d(u * scale, 0.3 * u * scale, 0);
        if (!l.Query(x, Eigen::Vector3f::UnitZ(), &L)) continue;
        ASSERT_TRUE(L.allFinite());
        worst = std::max(worst, std::abs(L.x() - f(u * scale, 0.3 * u * scale)));
        ++checked;
      }
      EXPECT_GT(checked, 8) << "scale " << scale << " offset " << offset;
      // At 1e4 m, float sample positions carry ~0.5 mm of rounding: the field's 2 /m slope
      // turns that into ~1e-3 of radiance. At 1e-3 m the gamma2 b^-4 penalty (it has units of
      // m^4, so Eq. 8 is not scale-free) pushes every b to its cap; the fit stays within 3
      // noise sigmas.
      EXPECT_LT(worst, offset > 0 ? 0.01 : (scale < 1 ? 0.015 : 0.006))
          << "scale " << scale << " offset " << offset;
    }
  }
}

TEST(LearnerStability, AllSaturatedAndAllBlackInput) {
  for (float value : {1.0f, 0.0f}) {
    IlluminationLearner l;
    std::mt19937 rng(6);
    for (int frame = 0; frame < 5; ++frame) {
      auto s = PlaneSamples(
          Eigen::Vector3d::Zero(), kX, kY, 0.1, 0.004, [&](double, double) { return Grey(value); },
          0.0, rng);
      s.flags.assign(s.x.size(), value == 1.0f ? core::kSampleSaturated : 0);
      l.LearnFrame(s.Batch());
    }
    ASSERT_GT(l.models(), 0u);
    size_t saturated = 0;
    for (size_t i = 0; i < l.models(); ++i) {
      EXPECT_TRUE(l.model(i).rls.beta.allFinite());
      EXPECT_TRUE(l.model(i).rls.Unpack().P.allFinite());
      saturated += l.Saturated(i);
    }
    EXPECT_EQ(saturated, value == 1.0f ? l.models() : 0u);
    Eigen::Vector3d L;
    ASSERT_TRUE(l.Query(Eigen::Vector3d(0.01, 0.02, 0), Eigen::Vector3f::UnitZ(), &L));
    EXPECT_NEAR(L.x(), value, 1e-6);
  }
}

// A source under a photometric gain above 1: its clipped samples, divided by the gain, read 0.6,
// below tau_max. The models that learned nearly only clipped samples are saturated all the same,
// in every channel, until the light there changes and they start over; those of the same
// radiance unclipped are not, nor those of a surface lit up to the top code, which clips every
// other sample.
TEST(Learner, ModelsOfClippedSamplesAreSaturatedBelowTauMax) {
  for (int clipped_every : {1, 2, 0}) {  // every sample, every other one, none
    const bool clipped = clipped_every == 1;
    IlluminationLearner l;
    std::mt19937 rng(8);
    auto learn = [&](double value, int every) {
      auto s = PlaneSamples(
          Eigen::Vector3d::Zero(), kX, kY, 0.1, 0.004, [&](double, double) { return Grey(value); },
          0.0, rng);
      s.flags.assign(s.x.size(), 0);
      for (size_t i = 0; every > 0 && i < s.flags.size(); i += every) {
        s.flags[i] = core::kSampleSaturated;
      }
      l.LearnFrame(s.Batch());
    };
    // More clipped frames than the unclipped ones below: a count of clipped samples that the
    // change left standing would outweigh what came after it.
    for (int f = 0; f < 30; ++f) learn(0.6, clipped_every);
    ASSERT_GT(l.models(), 0u);
    size_t saturated = 0;
    for (size_t i = 0; i < l.models(); ++i) {
      ASSERT_LT(l.model(i).Intercept().maxCoeff(), LearnerParams{}.tau_max);
      saturated += l.Saturated(i);
      if (l.Saturated(i)) {
        EXPECT_EQ(l.model(i).SaturatedChannels(LearnerParams{}.tau_max), 0b111);
      }
    }
    EXPECT_EQ(saturated, clipped ? l.models() : 0u) << "clipped every " << clipped_every;
    if (!clipped) continue;
    // The light there dims, below the top code: change detection starts each model over.
    for (int f = 0; f < 10; ++f) learn(0.2, 0);
    size_t reset = 0;
    saturated = 0;
    for (size_t i = 0; i < l.models(); ++i) {
      reset += l.model(i).resets > 0;
      saturated += l.Saturated(i);
    }
    EXPECT_GT(reset, l.models() / 2);
    EXPECT_LE(saturated, l.models() - reset);
  }
}

TEST(LearnerStability, NanAndInfSamplesAreRejectedAndCounted) {
  IlluminationLearner l;
  std::mt19937 rng(7);
  auto s = PlaneSamples(
      Eigen::Vector3d::Zero(), kX, kY, 0.1, 0.004, [](double, double) { return Grey(0.5); }, 0.0,
      rng);
  const size_t n = s.x.size();
  s.x[3].x() = NAN;
  s.y[10].y() = INFINITY;
  s.n[20] = Eigen::Vector3f(NAN, 0, 1);
  s.n[21] = Eigen::Vector3f(0, 0, 0);  // not a unit normal
  s.flags.assign(n, 0);
  s.flags[30] = core::kSampleRejectNoHit;
  LearnStats st = l.LearnFrame(s.Batch());
  EXPECT_EQ(st.rejected_nonfinite, 4u);
  EXPECT_EQ(st.rejected_flagged, 1u);
  EXPECT_EQ(st.used, n - 5);
  EXPECT_EQ(l.total_rejected_nonfinite(), 4u);
  for (size_t i = 0; i < l.models(); ++i) EXPECT_TRUE(l.model(i).rls.beta.allFinite());
}

TEST(Learner, ResultsDoNotDependOnTheThreadCount) {
  auto run = [](int threads) {
    tbb::global_control limit(tbb::global_control::max_allowed_parallelism, threads);
    IlluminationLearner l;
    std::mt19937 rng(8);
    for (int frame = 0; frame < 5; ++frame) {
      auto s = PlaneSamples(
          Eigen::Vector3d::Zero(), kX, kY, 0.15, 0.003,
          [](double u, double v) { return Grey(Pattern(u, v)); }, 0.01, rng);
      l.LearnFrame(s.Batch());
    }
    return l;
  };
  IlluminationLearner one = run(1), two = run(2);
  ASSERT_EQ(one.models(), two.models());
  for (size_t i = 0; i < one.models(); ++i) {
    ASSERT_EQ(one.model(i).rls.beta, two.model(i).rls.beta) << "model " << i;
    ASSERT_EQ(one.model(i).b, two.model(i).b) << "model " << i;
  }
}

// A snapshot held while a frame is learned makes the learner copy the grid it shares
// (copy-on-write); what the frame learns must not depend on that.
TEST(Learner, ResultsDoNotDependOnSnapshotsBeingHeld) {
  auto run = [](bool hold) {
    IlluminationLearner l;
    std::mt19937 rng(10);
    std::shared_ptr<const IlluminationField> held;
    for (int frame = 0; frame < 5; ++frame) {
      if (hold) held = l.Snapshot();
      // The plane moves on, so every frame creates models among those it finds.
      auto s = PlaneSamples(
          Eigen::Vector3d(0.04 * frame, 0, 0), kX, kY, 0.08, 0.003,
          [](double u, double v) { return Grey(Pattern(u, v)); }, 0.01, rng);
      l.LearnFrame(s.Batch());
    }
    return l;
  };
  IlluminationLearner free = run(false), held = run(true);
  ASSERT_EQ(free.models(), held.models());
  for (size_t i = 0; i < free.models(); ++i) {
    ASSERT_EQ(free.model(i).x_c, held.model(i).x_c) << "model " << i;
    ASSERT_EQ(free.model(i).rls.beta, held.model(i).rls.beta) << "model " << i;
  }
}

TEST(Learner, SnapshotsStayConsistentWhileLearningGoesOn) {
  IlluminationLearner l;
  std::mt19937 rng(9);
  auto learn = [&](double value) {
    auto s = PlaneSamples(
        Eigen::Vector3d::Zero(), kX, kY, 0.1, 0.004, [&](double, double) { return Grey(value); },
        0.0, rng);
    l.LearnFrame(s.Batch());
  };
  for (int f = 0; f < 5; ++f) learn(0.2);
  auto snap = l.Snapshot();
  Eigen::Vector3f before;
  ASSERT_TRUE(snap->Query(Eigen::Vector3f(0.01f, 0.01f, 0), Eigen::Vector3f::UnitZ(), &before));
  for (int f = 0; f < 10; ++f) learn(0.9);
  Eigen::Vector3f after, live;
  ASSERT_TRUE(snap->Query(Eigen::Vector3f(0.01f, 0.01f, 0), Eigen::Vector3f::UnitZ(), &after));
  EXPECT_EQ(before, after) << "a published snapshot changed under its reader";
  ASSERT_TRUE(
      l.Snapshot()->Query(Eigen::Vector3f(0.01f, 0.01f, 0), Eigen::Vector3f::UnitZ(), &live));
  EXPECT_NEAR(live.x(), 0.9, 0.02);
  EXPECT_GT(l.Snapshot()->version(), snap->version());
}

TEST(LearnerStability, AnEmptyBatchChangesNothing) {
  IlluminationLearner l;
  SampleBatch empty;
  LearnStats s = l.LearnFrame(empty);
  EXPECT_EQ(s.samples, 0u);
  EXPECT_EQ(l.models(), 0u);
  std::mt19937 rng(5);
  auto plane = PlaneSamples(
      Eigen::Vector3d::Zero(), kX, kY, 0.05, 0.004, [](double, double) { return Grey(0.4); }, 0,
      rng);
  l.LearnFrame(plane.Batch());
  const size_t models = l.models();
  const uint64_t version = l.version();
  s = l.LearnFrame(empty);
  EXPECT_EQ(s.used, 0u);
  EXPECT_EQ(l.models(), models);
  Eigen::Vector3d L;
  ASSERT_TRUE(l.Query(Eigen::Vector3d(0.01, 0, 0), Eigen::Vector3f::UnitZ(), &L));
  EXPECT_NEAR(L.x(), 0.4, 1e-3);
  EXPECT_GE(l.version(), version);
}

TEST(Learner, BadParametersAreRejected) {
  LearnerParams p;
  p.eps = 0;
  EXPECT_THROW(IlluminationLearner{p}, std::invalid_argument);
  p = LearnerParams{};
  p.bandwidth.b_max = 1.0;  // reaches beyond the 0.2 m search radius
  EXPECT_THROW(IlluminationLearner{p}, std::invalid_argument);
  // A grid cell so small that indexing one model would loop over astronomically many cells.
  for (double cell : {1e-300, -1.0, 1e300, std::nan("")}) {
    p = LearnerParams{};
    p.grid_cell_m = cell;
    EXPECT_THROW(IlluminationLearner{p}, std::invalid_argument) << cell;
  }
  p = LearnerParams{};
  p.grid_cell_m = 0.05;
  EXPECT_NO_THROW(IlluminationLearner{p});
  for (double mb : {-1.0, std::nan(""), double{INFINITY}}) {
    p = LearnerParams{};
    p.memory_budget_mb = mb;
    EXPECT_THROW(IlluminationLearner{p}, std::invalid_argument) << mb;
  }
  p = LearnerParams{};
  p.budget_prune_to = p.budget_prune_at;
  EXPECT_THROW(IlluminationLearner{p}, std::invalid_argument);
  for (double widen : {0.5, 5.0, std::nan("")}) {
    p = LearnerParams{};
    p.budget_widen = widen;
    try {
      IlluminationLearner l(p);
      ADD_FAILURE() << "budget_widen " << widen << " was accepted";
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find("budget_widen"), std::string::npos) << e.what();
    }
  }
}

}  // namespace
}  // namespace relume::illum

#include <filesystem>
#include <fstream>

#include "lib/illum/model_file.h"

namespace relume::illum {
namespace {

namespace fs = std::filesystem;

IlluminationLearner Trained() {
  IlluminationLearner l;
  std::mt19937 rng(10);
  for (int f = 0; f < 3; ++f) {
    auto s = PlaneSamples(
        Eigen::Vector3d::Zero(), kX, kY, 0.08, 0.004,
        [](double u, double v) { return Grey(0.3 + u - v); }, 0.01, rng);
    l.LearnFrame(s.Batch());
  }
  return l;
}

TEST(ModelFile, SaveLoadRoundTripsTheEstimate) {
  IlluminationLearner a = Trained();
  const fs::path path = fs::temp_directory_path() / "relume_models.bin";
  SaveModels(a, a.grid_cell_m(), path.string());
  IlluminationLearner b;
  LoadModels(path.string(), &b);
  ASSERT_EQ(a.models(), b.models());
  for (double u : {-0.05, 0.0, 0.03}) {
    Eigen::Vector3d La, Lb;
    ASSERT_TRUE(a.Query(Eigen::Vector3d(u, 0.01, 0), Eigen::Vector3f::UnitZ(), &La));
    ASSERT_TRUE(b.Query(Eigen::Vector3d(u, 0.01, 0), Eigen::Vector3f::UnitZ(), &Lb));
    EXPECT_EQ(La, Lb);
  }
  // Learning can go on from a loaded file.
  std::mt19937 rng(11);
  auto s = PlaneSamples(
      Eigen::Vector3d::Zero(), kX, kY, 0.08, 0.004, [](double, double) { return Grey(0.5); }, 0,
      rng);
  EXPECT_NO_THROW(b.LearnFrame(s.Batch()));
}

std::string LoadError(const std::vector<uint8_t>& bytes) {
  const fs::path path = fs::temp_directory_path() / "relume_models_bad.bin";
  std::ofstream(path, std::ios::binary)
      .write(reinterpret_cast<const char*>(bytes.data()), bytes.size());
  IlluminationLearner l;
  try {
    LoadModels(path.string(), &l);
  } catch (const ModelFileError& e) {
    return e.what();
  }
  return "";
}

TEST(ModelFile, CorruptTruncatedAndWrongVersionFilesAreNamed) {
  IlluminationLearner a = Trained();
  const fs::path path = fs::temp_directory_path() / "relume_models_ok.bin";
  SaveModels(a, a.grid_cell_m(), path.string());
  std::ifstream in(path, std::ios::binary);
  const std::vector<uint8_t> good((std::istreambuf_iterator<char>(in)),
                                  std::istreambuf_iterator<char>());
  auto bad = good;
  bad[good.size() / 2] ^= 0x40;
  EXPECT_NE(LoadError(bad).find("corrupt model file"), std::string::npos);
  bad = good;
  bad.resize(good.size() - 100);
  EXPECT_NE(LoadError(bad).find("relume_models_bad.bin"), std::string::npos);
  bad = good;
  bad[8] = 7;  // version field
  EXPECT_NE(LoadError(bad).find("version 7"), std::string::npos) << LoadError(bad);
  EXPECT_NE(
      LoadError({'n', 'o', 't', ' ', 'a', ' ', 'f', 'i', 'l', 'e'}).find("not a relume model file"),
      std::string::npos);
  IlluminationLearner l;
  EXPECT_THROW(LoadModels("/no/such/models.bin", &l), ModelFileError);
}

}  // namespace
}  // namespace relume::illum
