// The live feedback's images against Eq. 4 asked at every pixel: at stride 1 the same answers,
// at stride k a blend where it stands for its pixel's own answer and never across a depth step,
// a crease, a hole or the edge of what was learned.
#include "lib/illum/feedback_image.h"

#include <cmath>
#include <random>
#include <stdexcept>
#include <vector>

#include <gtest/gtest.h>

#include "lib/core/param_error.h"
#include "lib/core/sample_flags.h"
#include "lib/illum/illumination_learner.h"
#include "tests/illum/synthetic.h"

namespace relume::illum {
namespace {

constexpr int kWidth = 96, kHeight = 64;
constexpr double kFocalPx = 400;
constexpr int kStepColumn = 40;  // plane A left of it, plane B (further) right of it
constexpr int kCreaseRow = 44;   // plane C (tilted 45 degrees) from here down

const Eigen::Vector3d kNormalC = Eigen::Vector3d(0, -1, -1).normalized();

Eigen::Vector3d Ray(int px, int py) {
  return {(px - kWidth / 2) / kFocalPx, (py - kHeight / 2) / kFocalPx, 1.0};
}

// Plane C meets plane A (z = 1) along row kCreaseRow.
Eigen::Vector3d PointOnC() {
  return Ray(0, kCreaseRow);
}

// Linear radiance on each plane, different on each: Eq. 4 over models that fit it exactly is the
// same linear function, which a bilinear blend of anchors on a plane facing the camera gives.
Eigen::Vector3f RadianceA(const Eigen::Vector3d& x) {
  return Eigen::Vector3f(0.3f + 0.4f * float(x.x()), 0.4f + 0.3f * float(x.y()), 0.5f);
}
Eigen::Vector3f RadianceB(const Eigen::Vector3d& x) {
  return Eigen::Vector3f(0.9f - 0.2f * float(x.y()), 0.8f, 0.7f + 0.3f * float(x.x()));
}
Eigen::Vector3f RadianceC(const Eigen::Vector3d& x) {
  return Eigen::Vector3f(0.1f, 0.15f + 0.2f * float(x.x()), 0.2f);
}

// The field: each plane scanned head-on a few times; plane B only for x < kLearnedB, so that
// the far right of the image lies beyond every model.
constexpr double kLearnedB = 0.08;
std::shared_ptr<const IlluminationField> LearnedField() {
  IlluminationLearner l;
  std::mt19937 rng(3);
  const Eigen::Vector3d X = Eigen::Vector3d::UnitX(), Y = Eigen::Vector3d::UnitY();
  auto on = [](const Eigen::Vector3d& o, const Eigen::Vector3d& u, const Eigen::Vector3d& v,
               Eigen::Vector3f (*L)(const Eigen::Vector3d&)) {
    return [=](double a, double b) { return L(o + a * u + b * v); };
  };
  const Eigen::Vector3d a0(-0.2, -0.1, 1.0), b0(0.1, -0.1, 1.25);
  const Eigen::Vector3d cu = X.cross(kNormalC), c0 = PointOnC() + 0.15 * cu;
  for (int frame = 0; frame < 3; ++frame) {
    // Y x X = -Z: both face the camera at the origin.
    l.LearnFrame(test::PlaneSamples(a0, Y, X, 0.3, 0.004, on(a0, Y, X, RadianceA), 0, rng).Batch());
    test::SampleArrays b =
        test::PlaneSamples(b0, Y, X, 0.3, 0.004, on(b0, Y, X, RadianceB), 0, rng);
    test::SampleArrays kept;
    kept.camera = b.camera;
    kept.focal_px = b.focal_px;
    for (size_t i = 0; i < b.x.size(); ++i) {
      if (b.x[i].x() < kLearnedB) kept.Add(b.x[i].cast<double>(), b.n[i], b.y[i]);
    }
    l.LearnFrame(kept.Batch());
    // cu x X = kNormalC.
    l.LearnFrame(
        test::PlaneSamples(c0, cu, X, 0.25, 0.004, on(c0, cu, X, RadianceC), 0, rng).Batch());
  }
  return l.Snapshot();
}

// The frame a camera at the origin sees: A | B above the crease, C below it, with holes,
// rejected samples and a sample whose position is not finite.
core::SurfaceSampleSet Frame() {
  core::SurfaceSampleSet s;
  s.image_width = kWidth;
  s.image_height = kHeight;
  s.focal_px = kFocalPx;
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> U(0, 1);
  for (int py = 0; py < kHeight; ++py) {
    for (int px = 0; px < kWidth; ++px) {
      const double r = U(rng);
      if (r < 0.01) continue;  // a hole: no sample
      const Eigen::Vector3d d = Ray(px, py);
      Eigen::Vector3d x, n;
      if (py >= kCreaseRow) {
        n = kNormalC;
        x = d * (kNormalC.dot(PointOnC()) / kNormalC.dot(d));
      } else {
        n = -Eigen::Vector3d::UnitZ();
        x = d * (px < kStepColumn ? 1.0 : 1.25);
      }
      s.position_world.push_back(x.cast<float>());
      s.normal_world.push_back(n.cast<float>());
      s.radiance_linear.push_back(Eigen::Vector3f::Constant(0.5f));
      s.pixel_index.push_back(static_cast<uint32_t>(py * kWidth + px));
      s.flags.push_back(r > 0.99 ? core::kSampleRejectGrazing : 0);
      if (r > 0.985 && r <= 0.99) s.position_world.back().y() = NAN;
    }
  }
  return s;
}

struct Images {
  std::vector<float> bgr = std::vector<float>(3 * kWidth * kHeight);
  std::vector<float> conf = std::vector<float>(kWidth * kHeight);
};

Images Make(FeedbackImage& f, const IlluminationField& field, const core::SurfaceSampleSet& s) {
  Images im;
  f.Make(field, s, im.bgr.data(), im.conf.data());
  return im;
}

FeedbackImageParams Stride(int k) {
  FeedbackImageParams p;
  p.stride = k;
  return p;
}

size_t Usable(const core::SurfaceSampleSet& s) {
  size_t u = 0;
  for (uint8_t f : s.flags) u += !(f & core::kSampleRejectMask);
  return u;
}

TEST(FeedbackImage, AtStrideOneEachPixelHasTheTileQuerysAnswerAndOthersAreNan) {
  const auto field = LearnedField();
  const core::SurfaceSampleSet s = Frame();
  FeedbackImage f(Stride(1));
  const Images im = Make(f, *field, s);
  std::vector<Eigen::Vector3f> L(s.size());
  std::vector<float> conf(s.size());
  PixelQuery q;
  q.Run(*field, s.position_world.data(), s.normal_world.data(), s.pixel_index.data(), s.size(),
        kWidth, kHeight, L.data(), conf.data());
  std::vector<bool> has(kWidth * kHeight, false);
  size_t answered = 0;
  for (size_t i = 0; i < s.size(); ++i) {
    const uint32_t p = s.pixel_index[i];
    if (s.flags[i] & core::kSampleRejectMask) continue;
    has[p] = true;
    // The same answer, NaN included (bitwise: the same query on the same points).
    EXPECT_EQ(std::isnan(L[i].z()), std::isnan(im.bgr[3 * p])) << p;
    if (!std::isnan(L[i].z())) {
      ++answered;
      EXPECT_EQ(im.bgr[3 * p], L[i].z()) << p;  // blue first
      EXPECT_EQ(im.bgr[3 * p + 1], L[i].y()) << p;
      EXPECT_EQ(im.bgr[3 * p + 2], L[i].x()) << p;
    }
    EXPECT_TRUE(im.conf[p] == conf[i] || (std::isnan(im.conf[p]) && std::isnan(conf[i]))) << p;
  }
  EXPECT_GT(answered, s.size() / 2);
  for (size_t p = 0; p < has.size(); ++p) {
    if (has[p]) continue;
    EXPECT_TRUE(std::isnan(im.bgr[3 * p]) && std::isnan(im.conf[p])) << p;
  }
  EXPECT_EQ(f.blended(), 0u);
}

// Every pixel at strides 2 and 3 against stride 1: within rounding where it was blended (the
// field is linear on each plane), the same answer where it was asked, and never a value where
// stride 1 has none. A blend across the step, the crease or the edge of plane B's models would
// miss by the radiance difference (0.1 to 0.6).
TEST(FeedbackImage, BlendsOnlyWithinASurfaceAndWhereEveryAnchorAnswers) {
  const auto field = LearnedField();
  const core::SurfaceSampleSet s = Frame();
  FeedbackImage exact(Stride(1));
  const Images ref = Make(exact, *field, s);
  for (int k : {2, 3}) {
    FeedbackImage f(Stride(k));
    const Images im = Make(f, *field, s);
    EXPECT_EQ(f.queried() + f.blended(), Usable(s)) << k;
    EXPECT_LT(f.queried(), Usable(s) / 2) << k;        // it saves queries
    EXPECT_GT(f.queried(), Usable(s) / (k * k)) << k;  // more than the anchors: some edges
    double worst = 0;
    size_t compared = 0, unanswered = 0, confs = 0, edge = 0;
    double conf_error = 0;
    for (size_t p = 0; p < ref.conf.size(); ++p) {
      for (int c = 0; c < 3; ++c) {
        const float e = ref.bgr[3 * p + c], a = im.bgr[3 * p + c];
        if (std::isnan(e) && !std::isnan(a)) {
          // Where the learned region ends raggedly, a pixel between anchors that answer may
          // itself lie just beyond every model: only there.
          const int px = int(p) % kWidth, py = int(p) / kWidth;
          EXPECT_TRUE(py < kCreaseRow && px >= kStepColumn &&
                      std::abs(Ray(px, py).x() * 1.25 - kLearnedB) < 0.01)
              << "stride " << k << " pixel " << p;
          edge += c == 0;
          continue;
        }
        ASSERT_EQ(std::isnan(e), std::isnan(a)) << "stride " << k << " pixel " << p;
        if (std::isnan(e)) continue;
        worst = std::max(worst, double(std::abs(a - e)));
        ++compared;
      }
      ASSERT_EQ(std::isnan(ref.conf[p]), std::isnan(im.conf[p])) << p;
      if (!std::isnan(ref.conf[p])) {
        conf_error += std::abs(im.conf[p] - ref.conf[p]);
        ++confs;
      }
      unanswered += std::isnan(ref.bgr[3 * p]) && !std::isnan(ref.conf[p]);
    }
    EXPECT_LT(worst, 1e-4) << "stride " << k;
    EXPECT_LT(conf_error / confs, 0.01) << "stride " << k;
    EXPECT_GT(compared, size_t{3 * kWidth * kHeight / 2});
    EXPECT_GT(unanswered, 50u);  // the part of plane B beyond its models
  }
}

TEST(FeedbackImage, RefusesAPixelOutsideTheImage) {
  const auto field = LearnedField();
  core::SurfaceSampleSet s = Frame();
  s.pixel_index[10] = kWidth * kHeight;
  std::vector<float> bgr(3 * kWidth * kHeight), conf(kWidth * kHeight);
  for (int k : {1, 2}) {
    FeedbackImage f(Stride(k));
    EXPECT_THROW(f.Make(*field, s, bgr.data(), conf.data()), std::invalid_argument) << k;
  }
  EXPECT_THROW(FeedbackImage(Stride(0)), core::ParamError);
  FeedbackImageParams wide = Stride(2);
  wide.same_surface_deg = 95;
  EXPECT_THROW(FeedbackImage{wide}, core::ParamError);
  FeedbackImageParams no_tiles = Stride(2);
  no_tiles.query.tile_points = 0;
  EXPECT_THROW(FeedbackImage{no_tiles}, core::ParamError);
}

}  // namespace
}  // namespace relume::illum

namespace relume::illum {
namespace {

// At a frame's gain g (RGB), each channel of the estimate is the field's times g, in the image's
// BGR order, blended pixels included; the confidence does not change. A gain that is not finite
// and positive is refused.
TEST(FeedbackImage, AtAFramesGainEachChannelIsTheFieldsTimesItsGain) {
  const auto field = LearnedField();
  const core::SurfaceSampleSet s = Frame();
  const Eigen::Vector3f g(1.7f, 0.6f, 2.5f);
  for (int k : {1, 2}) {
    FeedbackImage f(Stride(k));
    const Images ref = Make(f, *field, s);
    Images im;
    f.Make(*field, s, im.bgr.data(), im.conf.data(), g);
    size_t finite = 0;
    for (size_t p = 0; p < ref.conf.size(); ++p) {
      for (int c = 0; c < 3; ++c) {
        const float e = ref.bgr[3 * p + c] * g[2 - c], a = im.bgr[3 * p + c];
        ASSERT_EQ(std::isnan(e), std::isnan(a)) << "stride " << k << " pixel " << p;
        if (std::isnan(e)) continue;
        ASSERT_NEAR(a, e, 1e-6f * std::abs(e)) << "stride " << k << " pixel " << p << " c " << c;
        finite += c == 0;
      }
      ASSERT_TRUE(std::isnan(ref.conf[p]) ? std::isnan(im.conf[p]) : ref.conf[p] == im.conf[p]);
    }
    EXPECT_GT(finite, ref.conf.size() / 2) << k;
    for (const Eigen::Vector3f& bad :
         {Eigen::Vector3f(1, 0, 1), Eigen::Vector3f(1, NAN, 1), Eigen::Vector3f(-1, 1, 1)}) {
      EXPECT_THROW(f.Make(*field, s, im.bgr.data(), im.conf.data(), bad), std::invalid_argument);
    }
  }
}

}  // namespace
}  // namespace relume::illum
