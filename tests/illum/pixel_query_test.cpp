// The live feedback's tile query against Eq. 4 and the confidence summed over every model, one
// point at a time in double: the same answers, in any order of the points, with every model
// counted once.
#include "lib/illum/pixel_query.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <random>
#include <stdexcept>

#include <gtest/gtest.h>

#include "lib/illum/illumination_learner.h"
#include "tests/illum/synthetic.h"

namespace relume::illum {
namespace {

// A corner (floor z = 0 and wall x = 0) and a tilted panel, learned from a few frames each at
// different sample spacings, so that the models' bandwidths differ.
std::shared_ptr<const IlluminationField> CornerField() {
  IlluminationLearner l;
  std::mt19937 rng(7);
  const Eigen::Vector3d X = Eigen::Vector3d::UnitX(), Y = Eigen::Vector3d::UnitY(),
                        Z = Eigen::Vector3d::UnitZ();
  auto ramp = [](double u, double v) {
    return Eigen::Vector3f(0.3f + 0.8f * static_cast<float>(u), 0.5f,
                           0.4f - 0.6f * static_cast<float>(v * v));
  };
  for (int frame = 0; frame < 4; ++frame) {
    l.LearnFrame(test::PlaneSamples({0.3, 0.2, 0}, X, Y, 0.25, 0.004, ramp, 0.01, rng).Batch());
    l.LearnFrame(test::PlaneSamples({0, 0.2, 0.2}, Y, Z, 0.18, 0.007, ramp, 0.01, rng).Batch());
    l.LearnFrame(
        test::PlaneSamples({0.5, 0.6, 0.3}, (X - Z).normalized(), Y, 0.1, 0.003, ramp, 0.01, rng)
            .Batch());
  }
  return l.Snapshot();
}

struct Points {
  int width = 0, height = 0;
  std::vector<Eigen::Vector3f> x, n;
  std::vector<uint32_t> pixel;
};

// An image of the corner: the left half of the columns on the floor, the right half on the
// wall, neighbouring pixels neighbouring points (as a camera sees them), with holes (pixels
// without a point), points with no finite position or normal, and normals tilted up to 40
// degrees so that the normal gate decides some pairs.
Points CornerImage() {
  Points p;
  p.width = 150;
  p.height = 100;
  std::mt19937 rng(13);
  std::uniform_real_distribution<double> U(0, 1);
  for (int py = 0; py < p.height; ++py) {
    for (int px = 0; px < p.width; ++px) {
      const double r = U(rng);
      if (r < 0.05) continue;  // a hole
      Eigen::Vector3f x, n;
      if (px < p.width / 2) {
        x = Eigen::Vector3f(0.06f + 0.005f * px, -0.05f + 0.005f * py, 0);
        n = Eigen::Vector3f::UnitZ();
      } else {
        x = Eigen::Vector3f(0, -0.05f + 0.005f * py, 0.05f + 0.004f * (px - p.width / 2));
        n = Eigen::Vector3f::UnitX();
      }
      x += 0.0005f * Eigen::Vector3f::Random();
      if (r < 0.25) {
        const Eigen::Vector3f axis = Eigen::Vector3f::Random().normalized();
        n = Eigen::AngleAxisf(static_cast<float>(U(rng) * 40 * M_PI / 180), axis) * n;
      }
      if (r > 0.99) x.x() = NAN;
      if (r > 0.98 && r <= 0.99) n.y() = INFINITY;
      p.x.push_back(x);
      p.n.push_back(n);
      p.pixel.push_back(static_cast<uint32_t>(py * p.width + px));
    }
  }
  return p;
}

// Eq. 4 and the confidence at one point from every model of the field, in double; *margin gets
// how near the point lies to a threshold that decides whether a model is blended (relative).
void BruteForce(const IlluminationField& f, const Eigen::Vector3f& xf, const Eigen::Vector3f& n,
                Eigen::Vector3d* L, double* conf, double* W_out, double* margin) {
  const QueryParams& q = f.params();
  const double cos_gate = std::cos(q.gate.max_normal_angle_deg * M_PI / 180.0);
  const Eigen::Vector3d x = xf.cast<double>();
  double W = 0, C = 0;
  Eigen::Vector3d Y = Eigen::Vector3d::Zero();
  *margin = INFINITY;
  for (size_t i = 0; i < f.models(); ++i) {
    const LocalModel& m = f.model(i);
    const double nd = m.N_c.cast<double>().dot(n.cast<double>());
    const double pd = m.PlaneDistance(x);
    const Eigen::Vector2d t = m.Tangent(x);
    const double g = std::exp(-t.squaredNorm() / (2.0 * m.b * m.b));
    *margin = std::min({*margin, std::abs(nd - cos_gate),
                        std::abs(std::abs(pd) - q.gate.plane_distance_bandwidths * m.b) / m.b,
                        std::abs(g - q.query_eps) / q.query_eps});
    const double w = m.Weight(x, n, q.gate, cos_gate);
    if (w <= q.query_eps) continue;
    W += w;
    C += w * ModelConfidence(m);
    Y += w * m.Predict(t);
  }
  *W_out = W;
  *L = Y / W;
  *conf = W > 0 ? C / W * std::min(1.0, W / ConfidenceParams{}.full_weight) : 0.0;
}

enum class Answer { kNotFinite, kNearThreshold, kUnanswered, kAnswered };

// Checks point i's answers (L, conf) against BruteForce and says which kind of point it is.
Answer CheckPoint(const IlluminationField& field, const Points& p, size_t i,
                  const Eigen::Vector3f& L, float conf) {
  if (!p.x[i].allFinite() || !p.n[i].allFinite()) {
    EXPECT_TRUE(std::isnan(conf) && std::isnan(L.x())) << i;
    return Answer::kNotFinite;
  }
  Eigen::Vector3d Lref;
  double cref, W, margin;
  BruteForce(field, p.x[i], p.n[i], &Lref, &cref, &W, &margin);
  // Float and double may count a model differently within rounding of a threshold.
  if (margin < 1e-4) return Answer::kNearThreshold;
  if (W <= 0) {
    EXPECT_TRUE(std::isnan(L.x())) << i;
    EXPECT_EQ(conf, 0.0f) << i;
    return Answer::kUnanswered;
  }
  const double tol = 2e-5 * std::max(1.0, Lref.cwiseAbs().maxCoeff());
  for (int ch = 0; ch < 3; ++ch) EXPECT_NEAR(L[ch], Lref[ch], tol) << i << " channel " << ch;
  EXPECT_NEAR(conf, cref, 2e-5) << i;
  return Answer::kAnswered;
}

TEST(PixelQuery, AgreesWithEq4AndTheConfidenceSummedOverEveryModel) {
  const auto field = CornerField();
  ASSERT_GT(field->models(), 1000u);
  const Points p = CornerImage();
  for (int tile_points : {1, 3, 8}) {
    PixelQuery query({.tile_points = tile_points, .confidence = {}});
    std::vector<Eigen::Vector3f> L(p.x.size());
    std::vector<float> conf(p.x.size());
    query.Run(*field, p.x.data(), p.n.data(), p.pixel.data(), p.x.size(), p.width, p.height,
              L.data(), conf.data());
    size_t answered = 0, unanswered = 0, near_threshold = 0;
    for (size_t i = 0; i < p.x.size(); ++i) {
      const Answer a = CheckPoint(*field, p, i, L[i], conf[i]);
      answered += a == Answer::kAnswered;
      unanswered += a == Answer::kUnanswered;
      near_threshold += a == Answer::kNearThreshold;
    }
    EXPECT_GT(answered, p.x.size() / 2) << "tile_points " << tile_points;
    EXPECT_GT(unanswered, 100u) << "points beyond the learned patches, or gated off";
    EXPECT_LT(near_threshold, p.x.size() / 100);
  }
}

// RunToImages writes the same answers at each point's pixel, in BGR, and leaves the pixel of a
// point its flags reject as it was.
TEST(PixelQuery, WritesTheAnswersIntoImagesAtTheirPixels) {
  const auto field = CornerField();
  const Points p = CornerImage();
  const size_t pixels = size_t(p.width) * p.height;
  std::vector<uint8_t> flags(p.x.size(), 0);
  for (size_t i = 0; i < flags.size(); i += 3) flags[i] = 4;
  std::vector<float> bgr(3 * pixels, -7.0f), conf(pixels, -7.0f);
  PixelQuery query;
  query.RunToImages(*field, p.x.data(), p.n.data(), p.pixel.data(), p.x.size(), p.width, p.height,
                    {bgr.data(), conf.data(), flags.data(), 4, Eigen::Vector3f::Ones()});
  size_t answered = 0, kept = 0;
  for (size_t i = 0; i < p.x.size(); ++i) {
    const uint32_t px = p.pixel[i];
    if (flags[i]) {
      kept += bgr[3 * px] == -7.0f && bgr[3 * px + 2] == -7.0f && conf[px] == -7.0f;
      continue;
    }
    const Eigen::Vector3f L(bgr[3 * px + 2], bgr[3 * px + 1], bgr[3 * px]);
    answered += CheckPoint(*field, p, i, L, conf[px]) == Answer::kAnswered;
  }
  EXPECT_EQ(kept, (p.x.size() + 2) / 3);
  EXPECT_GT(answered, p.x.size() / 3);
  EXPECT_THROW(query.RunToImages(*field, p.x.data(), p.n.data(), p.pixel.data(), p.x.size(),
                                 p.width, p.height, {bgr.data(), nullptr}),
               std::invalid_argument);
  EXPECT_THROW(
      query.RunToImages(*field, p.x.data(), p.n.data(), p.pixel.data(), p.x.size(), p.width,
                        p.height, {bgr.data(), conf.data(), nullptr, 0, Eigen::Vector3f(1, 0, 1)}),
      std::invalid_argument);
}

TEST(PixelQuery, TheAnswersDoNotDependOnThePointsOrder) {
  const auto field = CornerField();
  const Points p = CornerImage();
  std::vector<size_t> perm(p.x.size());
  std::iota(perm.begin(), perm.end(), 0);
  std::shuffle(perm.begin(), perm.end(), std::mt19937(3));
  Points q = p;
  for (size_t k = 0; k < perm.size(); ++k) {
    q.x[k] = p.x[perm[k]];
    q.n[k] = p.n[perm[k]];
    q.pixel[k] = p.pixel[perm[k]];
  }
  PixelQuery query;
  std::vector<Eigen::Vector3f> L(p.x.size()), Lq(p.x.size());
  std::vector<float> c(p.x.size()), cq(p.x.size());
  query.Run(*field, p.x.data(), p.n.data(), p.pixel.data(), p.x.size(), p.width, p.height, L.data(),
            c.data());
  query.Run(*field, q.x.data(), q.n.data(), q.pixel.data(), q.x.size(), q.width, q.height,
            Lq.data(), cq.data());
  for (size_t k = 0; k < perm.size(); ++k) {
    const size_t i = perm[k];
    for (int ch = 0; ch < 3; ++ch) {
      if (std::isnan(L[i][ch])) {
        EXPECT_TRUE(std::isnan(Lq[k][ch])) << i;
      } else {
        EXPECT_EQ(L[i][ch], Lq[k][ch]) << i;
      }
    }
    if (std::isnan(c[i])) {
      EXPECT_TRUE(std::isnan(cq[k])) << i;
    } else {
      EXPECT_EQ(c[i], cq[k]) << i;
    }
  }
}

TEST(PixelQuery, GroupsOfPointsInAnyOrderGetEq4AndTheConfidenceSummedOverEveryModel) {
  const auto field = CornerField();
  const Points p = CornerImage();
  // The points shuffled: groups hold points from all over.
  std::vector<uint32_t> order(p.x.size());
  std::iota(order.begin(), order.end(), 0u);
  std::shuffle(order.begin(), order.end(), std::mt19937(5));
  const uint32_t skipped = order.back();  // not asked: its entries are left as they were
  order.pop_back();
  for (int tile_points : {1, 3, 8}) {
    PixelQuery query({.tile_points = tile_points, .confidence = {}});
    std::vector<Eigen::Vector3f> L(p.x.size(), Eigen::Vector3f::Constant(7.0f)), L_only(L);
    std::vector<float> conf(p.x.size(), 7.0f);
    query.RunGroups(*field, p.x.data(), p.n.data(), p.x.size(), order.data(), order.size(),
                    L.data(), conf.data());
    query.RunGroups(*field, p.x.data(), p.n.data(), p.x.size(), order.data(), order.size(),
                    L_only.data(), nullptr);
    EXPECT_EQ(L[skipped], Eigen::Vector3f::Constant(7.0f));
    EXPECT_EQ(conf[skipped], 7.0f);
    size_t answered = 0;
    for (uint32_t i : order) {
      for (int ch = 0; ch < 3; ++ch) {
        EXPECT_TRUE(L[i][ch] == L_only[i][ch] ||
                    (std::isnan(L[i][ch]) && std::isnan(L_only[i][ch])))
            << "the confidence changes no estimate, point " << i;
      }
      answered += CheckPoint(*field, p, i, L[i], conf[i]) == Answer::kAnswered;
    }
    EXPECT_GT(answered, p.x.size() / 2) << "tile_points " << tile_points;
  }
  std::vector<uint32_t> bad = order;
  bad[9] = static_cast<uint32_t>(p.x.size());
  std::vector<Eigen::Vector3f> L(p.x.size());
  try {
    PixelQuery().RunGroups(*field, p.x.data(), p.n.data(), p.x.size(), bad.data(), bad.size(),
                           L.data(), nullptr);
    FAIL() << "accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("order entry 9"), std::string::npos) << e.what();
  }
}

TEST(PixelQuery, AFieldWithoutModelsAnswersNothing) {
  IlluminationLearner empty;
  const Points p = CornerImage();
  std::vector<Eigen::Vector3f> L(p.x.size());
  std::vector<float> conf(p.x.size());
  PixelQuery().Run(*empty.Snapshot(), p.x.data(), p.n.data(), p.pixel.data(), p.x.size(), p.width,
                   p.height, L.data(), conf.data());
  for (size_t i = 0; i < p.x.size(); ++i) {
    EXPECT_TRUE(std::isnan(L[i].x())) << i;
    if (p.x[i].allFinite() && p.n[i].allFinite()) {
      EXPECT_EQ(conf[i], 0.0f) << i;
    } else {
      EXPECT_TRUE(std::isnan(conf[i])) << i;
    }
  }
}

TEST(PixelQuery, APixelOutsideTheImageIsRefusedByIndex) {
  const auto field = CornerField();
  Points p = CornerImage();
  p.pixel[17] = static_cast<uint32_t>(p.width * p.height);
  std::vector<Eigen::Vector3f> L(p.x.size());
  std::vector<float> conf(p.x.size());
  try {
    PixelQuery().Run(*field, p.x.data(), p.n.data(), p.pixel.data(), p.x.size(), p.width, p.height,
                     L.data(), conf.data());
    FAIL() << "accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("point 17"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace relume::illum
