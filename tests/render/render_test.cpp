// AR rendering against closed forms: white furnace, GGX energy, exact mirror, bit-exact
// pass-through, occluders that only darken (black) or also brighten (white), culling, HDR fit,
// denoising.

#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>

#include <sys/resource.h>

#include <gtest/gtest.h>

#include "lib/eval/eval_views.h"

#include "lib/geometry/primitive_meshes.h"
#include "lib/graph/process_setup.h"
#include "lib/io/calibration_io.h"
#include "lib/render/ar_renderer.h"
#include "lib/render/bsdf.h"
#include "lib/render/compositor.h"
#include "lib/render/denoiser.h"
#include "lib/render/differential_renderer.h"
#include "lib/render/hdr_fit.h"
#include "lib/render/sampling.h"
#include "lib/render/virtual_scene.h"

namespace relume::render {
namespace {

namespace fs = std::filesystem;

// Radiance leaving distant points as a function of position only.
class FunctionRadiance final : public DistantRadiance {
 public:
  explicit FunctionRadiance(std::function<Eigen::Vector3f(const Eigen::Vector3f&)> f)
      : f_(std::move(f)) {}
  bool Radiance(const Eigen::Vector3f& x, const Eigen::Vector3f&, const Eigen::Vector3f&,
                Eigen::Vector3f* L) const override {
    *L = f_(x);
    return true;
  }

 private:
  std::function<Eigen::Vector3f(const Eigen::Vector3f&)> f_;
};

std::shared_ptr<const core::TriangleMesh> Room() {
  auto m = std::make_shared<core::TriangleMesh>();
  geometry::AddBox(m.get(), {-2, -2, 0}, {2, 2, 2.5});
  for (auto& t : m->triangles) std::swap(t[1], t[2]);
  return m;
}

core::VirtualObject Object(core::TriangleMesh mesh, core::Material mat, const char* name = "obj") {
  core::VirtualObject o;
  o.name = name;
  o.mesh = std::make_shared<const core::TriangleMesh>(std::move(mesh));
  o.material = mat;
  return o;
}

core::TriangleMesh Cube(const Eigen::Vector3f& lo, const Eigen::Vector3f& hi) {
  core::TriangleMesh m;
  geometry::AddBox(&m, lo, hi);
  return m;
}

core::CameraIntrinsics Intrinsics(int w = 96, int h = 72) {
  return {w, h, 80.0, 80.0, (w - 1) / 2.0, (h - 1) / 2.0, {}};
}

Eigen::Isometry3d LookAt(const Eigen::Vector3d& eye, const Eigen::Vector3d& target) {
  const Eigen::Vector3d z = (target - eye).normalized();
  Eigen::Vector3d x = z.cross(Eigen::Vector3d::UnitZ());
  if (x.norm() < 1e-6) x = Eigen::Vector3d::UnitX();
  x.normalize();
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear().col(0) = x;
  T.linear().col(1) = z.cross(x);
  T.linear().col(2) = z;
  T.translation() = eye;
  return T;
}

Eigen::Vector3f At(const cv::Mat& bgr, int v, int u) {
  const cv::Vec3f c = bgr.at<cv::Vec3f>(v, u);
  return {c[2], c[1], c[0]};
}

TEST(Furnace, LambertianSphereReturnsRhoTimesL) {
  const Eigen::Vector3f rho(0.7f, 0.5f, 0.3f), L(2.0f, 1.5f, 1.0f);
  core::Material m;
  m.albedo = rho;
  const ArScene scene(Room(), {Object(geometry::UvSphere({0, 0, 1}, 0.3f, 64), m)});
  const FunctionRadiance uniform([&](const Eigen::Vector3f&) { return L; });
  const geometry::PixelRayTable rays(Intrinsics());
  RenderParams p;
  p.spp = 4;
  const auto img = RenderDifferential(scene, uniform, rays, LookAt({0, -1.5, 1}, {0, 0, 1}), p);
  int checked = 0;
  for (int v = 0; v < img.M.rows; ++v) {
    for (int u = 0; u < img.M.cols; ++u) {
      if (img.M.at<float>(v, u) != 1.0f) continue;
      // Every bounce off a convex object reaches the uniform room at once: exact, no noise.
      EXPECT_NEAR((At(img.added, v, u) - rho.cwiseProduct(L)).cwiseAbs().maxCoeff(), 0, 1e-5);
      ++checked;
    }
  }
  EXPECT_GT(checked, 500);
}

TEST(Furnace, GgxReflectsNoMoreThanItReceives) {
  // Importance-sampled weights against an independent uniform-hemisphere estimate of
  // integral f cos, for a white metal and a dielectric: both agree, and neither exceeds 1.
  std::mt19937 gen(3);
  std::uniform_real_distribution<float> U(0, 1);
  for (float roughness : {0.2f, 0.5f, 0.9f}) {
    for (float metallic : {0.0f, 1.0f}) {
      core::Material m;
      m.type = core::MaterialType::kGlossy;
      m.albedo = Eigen::Vector3f::Ones();
      m.roughness = roughness;
      m.metallic = metallic;
      const Eigen::Vector3f wo = Eigen::Vector3f(0.5f, 0.1f, 0.8f).normalized();
      double is = 0, uni = 0;
      const int n = 400000;
      for (int i = 0; i < n; ++i) {
        BsdfSample s;
        if (SampleBsdf(m, wo, {U(gen), U(gen), U(gen)}, &s)) is += s.weight.x();
        const float z = U(gen), phi = 2 * static_cast<float>(M_PI) * U(gen);
        const float r = std::sqrt(std::max(0.0f, 1 - z * z));
        const Eigen::Vector3f wi(r * std::cos(phi), r * std::sin(phi), z);
        uni += EvalBsdf(m, wo, wi).x() * z * 2 * M_PI;
      }
      is /= n;
      uni /= n;
      EXPECT_LE(is, 1.0 + 0.01) << "roughness " << roughness << " metallic " << metallic;
      // Single-scatter GGX loses energy as roughness grows (Kulla & Conty 2017), never all.
      EXPECT_GT(is, roughness < 0.3f ? 0.95 : roughness < 0.6f ? 0.8 : 0.4);
      EXPECT_NEAR(is, uni, 0.03 * uni) << "pdf consistent with the sampled directions";
    }
  }
}

TEST(Mirror, ReflectionIsExact) {
  // A horizontal mirror square; the room's radiance varies with position, so any error in the
  // reflected direction shows.
  core::TriangleMesh quad;
  quad.vertices = {
      {-0.5f, -0.5f, 0.5f}, {0.5f, -0.5f, 0.5f}, {0.5f, 0.5f, 0.5f}, {-0.5f, 0.5f, 0.5f}};
  quad.triangles = {{0, 1, 2}, {0, 2, 3}};
  core::Material m;
  m.type = core::MaterialType::kMirror;
  m.albedo = Eigen::Vector3f(0.9f, 0.8f, 0.7f);
  const ArScene scene(Room(), {Object(quad, m)});
  auto f = [](const Eigen::Vector3f& x) {
    return Eigen::Vector3f(1 + 0.2f * x.x(), 1 + 0.3f * x.y(), 0.5f + 0.1f * x.z());
  };
  const FunctionRadiance field(f);
  const geometry::PixelRayTable rays(Intrinsics());
  const Eigen::Isometry3d T = LookAt({0.3, -1.2, 1.4}, {0, 0, 0.5});
  RenderParams p;
  p.spp = 1;
  p.jitter = false;
  const auto img = RenderDifferential(scene, field, rays, T, p);
  int checked = 0;
  for (int v = 0; v < img.M.rows; ++v) {
    for (int u = 0; u < img.M.cols; ++u) {
      if (img.M.at<float>(v, u) != 1.0f) continue;
      // Analytic: hit z = 0.5, flip d.z, intersect the room box.
      const Eigen::Vector3d o = T.translation();
      const Eigen::Vector3d d = (T.linear() * rays.Direction(u, v).cast<double>()).normalized();
      const double t = (0.5 - o.z()) / d.z();
      const Eigen::Vector3d x = o + t * d;
      const Eigen::Vector3d r(d.x(), d.y(), -d.z());
      double t_exit = 1e30;
      const Eigen::Vector3d lo(-2, -2, 0), hi(2, 2, 2.5);
      for (int a = 0; a < 3; ++a) {
        if (r[a] > 0) t_exit = std::min(t_exit, (hi[a] - x[a]) / r[a]);
        if (r[a] < 0) t_exit = std::min(t_exit, (lo[a] - x[a]) / r[a]);
      }
      const Eigen::Vector3f expected = m.albedo.cwiseProduct(f((x + t_exit * r).cast<float>()));
      EXPECT_NEAR((At(img.added, v, u) - expected).cwiseAbs().maxCoeff(), 0, 2e-4);
      ++checked;
    }
  }
  EXPECT_GT(checked, 300);
}

cv::Mat NoiseFrame(int w, int h) {
  cv::Mat bgr(h, w, CV_8UC3);
  cv::randu(bgr, cv::Scalar::all(0), cv::Scalar::all(256));
  return bgr;
}

TEST(Composite, WithoutObjectsEqualsTheFrameBitForBit) {
  core::CameraCalibration calib;
  calib.intrinsics = Intrinsics();
  ArRenderer r(Room(), {});
  const cv::Mat bgr = NoiseFrame(96, 72);
  const FunctionRadiance unused([](const Eigen::Vector3f&) { return Eigen::Vector3f::Ones(); });
  auto field = std::shared_ptr<const core::RadianceField>();  // not even a field is needed
  const ArFrame f = r.Render(bgr, calib, LookAt({0, -1.5, 1}, {0, 0, 1}), field, 0);
  EXPECT_FALSE(f.traced);
  EXPECT_EQ(cv::norm(f.composite_bgr8, bgr, cv::NORM_INF), 0);
}

TEST(Composite, PixelsTheObjectsDoNotReachKeepTheirCodes) {
  core::Material m;
  const ArScene scene(Room(), {Object(Cube({-0.1f, -0.1f, 0}, {0.1f, 0.1f, 0.2f}), m)});
  const FunctionRadiance field([](const Eigen::Vector3f&) { return Eigen::Vector3f::Ones(); });
  core::CameraCalibration calib;
  calib.intrinsics = Intrinsics();
  const geometry::PixelRayTable rays(calib.intrinsics);
  const Eigen::Isometry3d T = LookAt({0, -1.5, 1.0}, {0, 0, 0.1});
  const auto img = RenderDifferential(scene, field, rays, T, RenderParams{});
  const cv::Mat bgr = NoiseFrame(96, 72);
  const cv::Mat out = CompositeBgr8(bgr, img.added, img.M, img.a, io::ColorLinearizer(calib));
  size_t untouched = 0, changed = 0;
  for (int v = 0; v < bgr.rows; ++v) {
    for (int u = 0; u < bgr.cols; ++u) {
      if (img.M.at<float>(v, u) == 0 && img.a.at<float>(v, u) == 0) {
        ASSERT_EQ(out.at<cv::Vec3b>(v, u), bgr.at<cv::Vec3b>(v, u));
        ++untouched;
      } else {
        changed += out.at<cv::Vec3b>(v, u) != bgr.at<cv::Vec3b>(v, u);
      }
    }
  }
  EXPECT_GT(untouched, 3000u);
  EXPECT_GT(changed, 50u);
}

// Bright wall at x = +2, dim elsewhere: light comes from one side.
Eigen::Vector3f OneSided(const Eigen::Vector3f& x) {
  return x.x() > 1.99f ? Eigen::Vector3f::Constant(5.0f) : Eigen::Vector3f::Constant(0.1f);
}

DifferentialImage Occluder(float albedo, int spp) {
  core::Material m;
  m.albedo = Eigen::Vector3f::Constant(albedo);
  // Floor-standing cube; the local box (x 1.6) covers the floor around it.
  const ArScene scene(Room(), {Object(Cube({-0.15f, -0.15f, 0}, {0.15f, 0.15f, 0.3f}), m)}, 1.6);
  const FunctionRadiance field(OneSided);
  const geometry::PixelRayTable rays(Intrinsics());
  RenderParams p;
  p.spp = spp;
  p.rho = Eigen::Vector3f::Constant(0.6f);
  return RenderDifferential(scene, field, rays, LookAt({0, -1.2, 1.2}, {0, 0, 0}), p);
}

class UniformField final : public core::RadianceField {
 public:
  bool Query(const Eigen::Vector3f&, const Eigen::Vector3f&, Eigen::Vector3f* L) const override {
    *L = Eigen::Vector3f(0.6f, 0.5f, 0.4f);
    return true;
  }
  size_t MemoryBytes() const override { return 0; }
};

long MinorFaults() {
  rusage ru{};
  getrusage(RUSAGE_SELF, &ru);
  return ru.ru_minflt;
}

// ctest runs each test in a process of its own, so the heap starts small: a 640x480 frame's
// buffers (tens of MB) are faulted in by whichever frame comes first, and kept for the next by
// the process setup that relume's executables make.
TEST(Prepare, TheFirstFrameAfterItFaultsInNoBuffersAndEveryFrameLooksTheSame) {
  graph::ConfigureProcessForStreaming();
  core::CameraCalibration calib;
  calib.intrinsics = {640, 480, 520.0, 520.0, 319.5, 239.5, {}};
  core::Material diffuse, glossy;
  glossy.type = core::MaterialType::kGlossy;
  const std::vector<core::VirtualObject> objects = {
      Object(Cube({-0.3f, -0.3f, 0}, {0.0f, 0.0f, 0.3f}), diffuse, "cube"),
      Object(Cube({0.05f, 0.0f, 0}, {0.3f, 0.3f, 0.5f}), glossy, "box")};
  ArRendererParams params;
  params.rho_fixed = Eigen::Vector3f::Constant(0.5f);
  const auto field = std::make_shared<const UniformField>();
  const cv::Mat bgr = NoiseFrame(640, 480);
  const std::vector<Eigen::Isometry3d> views = {LookAt({0, -1.5, 1.0}, {0, 0, 0.2}),
                                                LookAt({0.1, -1.5, 1.0}, {0, 0, 0.2}),
                                                LookAt({0.8, -1.2, 1.2}, {0, 0, 0.2})};
  ArRenderer prepared(Room(), params), plain(Room(), params);
  prepared.Place(objects);
  plain.Place(objects);
  const long before = MinorFaults();
  EXPECT_GT(prepared.Prepare(calib, 640, 480, views[0]), 0.0);
  const long in_prepare = MinorFaults() - before;
  std::vector<ArFrame> first;
  for (size_t k = 0; k < views.size(); ++k) {
    const long f0 = MinorFaults();
    first.push_back(prepared.Render(bgr, calib, views[k], field, k));
    if (k == 0) {
      const long in_first = MinorFaults() - f0;
      std::cout << "page faults: Prepare " << in_prepare << ", first frame " << in_first << "\n";
      EXPECT_GT(in_prepare, 2000) << "a 640x480 frame's buffers are thousands of pages";
      EXPECT_LT(in_first, in_prepare / 8);
    }
  }
  // Prepare leaves no history, fit or random state behind.
  for (size_t k = 0; k < views.size(); ++k) {
    const ArFrame f = plain.Render(bgr, calib, views[k], field, k);
    ASSERT_TRUE(f.traced && first[k].traced);
    EXPECT_GT(f.diff.stats.pixels_traced, 1000u);
    EXPECT_EQ(cv::norm(f.composite_bgr8, first[k].composite_bgr8, cv::NORM_INF), 0) << k;
    EXPECT_EQ(cv::norm(f.added_filtered, first[k].added_filtered, cv::NORM_INF), 0) << k;
  }
}

// A camera under auto exposure records a frame at gain g over the field's units: the same frame
// taken at g composites as the frame at 1 times g (in linear terms), and the fitted reflectance
// is the same, since the fit compares the field with I_B / g.
TEST(ArRenderer, AFrameAtItsCamerasGainGetsTheAddedLightAtThatGain) {
  core::CameraCalibration calib;
  calib.intrinsics = Intrinsics();
  const io::ColorLinearizer lin(calib);
  core::Material m;
  m.albedo = Eigen::Vector3f(0.7f, 0.6f, 0.5f);
  const std::vector<core::VirtualObject> objects = {
      Object(Cube({-0.2f, -0.2f, 0}, {0.2f, 0.2f, 0.4f}), m)};
  const auto field = std::make_shared<const UniformField>();
  const Eigen::Isometry3d T = LookAt({0, -1.5, 1.0}, {0, 0, 0.2});
  const Eigen::Vector3f g(1.6f, 1.3f, 0.8f);
  const cv::Mat at_one(72, 96, CV_8UC3,
                       cv::Scalar(lin.Code(0.3f), lin.Code(0.35f), lin.Code(0.4f)));
  cv::Mat at_g = at_one.clone();
  for (auto it = at_g.begin<cv::Vec3b>(); it != at_g.end<cv::Vec3b>(); ++it) {
    for (int k = 0; k < 3; ++k) (*it)[k] = lin.Code(g[2 - k] * lin.Linear((*it)[k]));
  }
  ArRenderer one(Room(), {}), gained(Room(), {});
  one.Place(objects);
  gained.Place(objects);
  gained.SetFrameGain(g);
  const ArFrame a = one.Render(at_one, calib, T, field, 0);
  const ArFrame b = gained.Render(at_g, calib, T, field, 0);
  ASSERT_TRUE(a.traced && b.traced && one.fit() && gained.fit());
  EXPECT_LT((one.fit()->rho - gained.fit()->rho).cwiseAbs().maxCoeff(), 0.02f)
      << one.fit()->rho.transpose() << " against " << gained.fit()->rho.transpose();
  size_t touched = 0;
  double worst = 0;
  for (int v = 0; v < 72; ++v) {
    for (int u = 0; u < 96; ++u) {
      if (a.diff.M.at<float>(v, u) == 0 && a.diff.a.at<float>(v, u) == 0) continue;
      ++touched;
      for (int k = 0; k < 3; ++k) {
        const double expected = g[2 - k] * lin.Linear(a.composite_bgr8.at<cv::Vec3b>(v, u)[k]);
        const double got = lin.Linear(b.composite_bgr8.at<cv::Vec3b>(v, u)[k]);
        // Relative, but near black a code step is most of the value.
        worst = std::max(worst, std::abs(got - expected) / (expected + 0.01));
      }
    }
  }
  EXPECT_GT(touched, 500u);
  EXPECT_LT(worst, 0.05) << "the composite at gain g against g times the one at 1";
  EXPECT_THROW(gained.SetFrameGain(Eigen::Vector3f(1, NAN, 1)), std::invalid_argument);
  EXPECT_THROW(gained.SetFrameGain(Eigen::Vector3f(1, 0, 1)), std::invalid_argument);
}

TEST(Occluder, BlackOnlyDarkensWhiteAlsoBrightens) {
  const auto black = Occluder(0.0f, 64);
  const auto white = Occluder(1.0f, 64);
  float black_min = 0, black_max = -1, white_max = 0;
  for (int v = 0; v < black.M.rows; ++v) {
    for (int u = 0; u < black.M.cols; ++u) {
      if (black.M.at<float>(v, u) > 0 || black.a.at<float>(v, u) == 0) continue;
      const Eigen::Vector3f d = At(black.added, v, u);
      black_min = std::min(black_min, d.minCoeff());
      black_max = std::max(black_max, d.maxCoeff());
      if (white.M.at<float>(v, u) == 0)
        white_max = std::max(white_max, At(white.added, v, u).maxCoeff());
    }
  }
  EXPECT_LT(black_min, -0.05f) << "the black cube casts a shadow";
  EXPECT_LE(black_max, 1e-6f) << "and never brightens anything";
  EXPECT_GT(white_max, 0.02f) << "the white cube lights the floor beside it";
}

TEST(Culling, OnlyPixelsThatCanSeeTheLocalRegionAreTraced) {
  core::Material diffuse;
  const std::vector<core::VirtualObject> objs = {
      Object(Cube({-0.1f, -0.1f, 0}, {0.1f, 0.1f, 0.2f}), diffuse)};
  const ArScene scene(Room(), objs);
  const FunctionRadiance field([](const Eigen::Vector3f&) { return Eigen::Vector3f::Ones(); });
  const geometry::PixelRayTable rays(Intrinsics());
  const Eigen::Isometry3d T = LookAt({0.4, -1.5, 1.0}, {0, 0, 0.1});
  const auto img = RenderDifferential(scene, field, rays, T, RenderParams{});
  const cv::Mat cov = LocalCoverage(scene, rays, T);
  EXPECT_EQ(img.stats.pixels_traced, static_cast<uint64_t>(cv::countNonZero(cov)));
  EXPECT_LT(img.stats.pixels_traced, img.stats.pixels / 4);
  EXPECT_EQ(img.stats.specular_events, 0u) << "diffuse objects spawn no specular work";
  // Brute force: every pixel whose centre ray enters the local box is covered.
  const Eigen::AlignedBox3f box = scene.local_box();
  size_t enter = 0;
  for (int v = 0; v < rays.height(); ++v) {
    for (int u = 0; u < rays.width(); ++u) {
      const Eigen::Vector3f o = T.translation().cast<float>();
      const Eigen::Vector3f d = T.linear().cast<float>() * rays.Direction(u, v);
      float t0 = 0, t1 = 1e30f;
      for (int a = 0; a < 3; ++a) {
        float ta = (box.min()[a] - o[a]) / d[a], tb = (box.max()[a] - o[a]) / d[a];
        if (ta > tb) std::swap(ta, tb);
        t0 = std::max(t0, ta);
        t1 = std::min(t1, tb);
      }
      if (t0 <= t1) {
        ++enter;
        EXPECT_TRUE(cov.at<uint8_t>(v, u)) << u << "," << v;
      }
      if (!cov.at<uint8_t>(v, u)) {
        EXPECT_EQ(img.M.at<float>(v, u), 0);
        EXPECT_EQ(img.a.at<float>(v, u), 0);
      }
    }
  }
  EXPECT_GT(enter, 100u);
  core::Material mirror;
  mirror.type = core::MaterialType::kMirror;
  const ArScene shiny(Room(), {Object(Cube({-0.1f, -0.1f, 0}, {0.1f, 0.1f, 0.2f}), mirror)});
  EXPECT_GT(RenderDifferential(shiny, field, rays, T, RenderParams{}).stats.specular_events, 0u);
}

TEST(RenderStability, ExtremeViewsAndANonFiniteFieldStayFinite) {
  core::Material m;
  const ArScene scene(Room(), {Object(Cube({-0.1f, -0.1f, 0}, {0.1f, 0.1f, 0.2f}), m)});
  const geometry::PixelRayTable rays(Intrinsics());
  const FunctionRadiance ok([](const Eigen::Vector3f&) { return Eigen::Vector3f::Ones(); });
  // The objects behind the camera: nothing can be traced.
  const auto behind =
      RenderDifferential(scene, ok, rays, LookAt({0, -1.0, 0.1}, {0, -2, 0.1}), RenderParams{});
  EXPECT_EQ(behind.stats.pixels_traced, 0u);
  // The camera inside the local region: every pixel may see it.
  const auto inside = RenderDifferential(scene, ok, rays, LookAt({0.0, -0.08, 0.15}, {0, 0.5, 0.1}),
                                         RenderParams{});
  EXPECT_EQ(inside.stats.pixels_traced, inside.stats.pixels);
  // The local box straddling the camera plane: still a finite, exact coverage.
  const auto straddle = RenderDifferential(
      scene, ok, rays, LookAt({0.0, -0.25, 0.1}, {1, -0.25, 0.1}), RenderParams{});
  EXPECT_LT(straddle.stats.pixels_traced, straddle.stats.pixels);
  // Every image of those views is finite, with coverages in [0, 1].
  for (const auto* r : {&behind, &inside, &straddle}) {
    EXPECT_TRUE(cv::checkRange(r->added)) << "non-finite added radiance";
    for (const cv::Mat* m : {&r->M, &r->a}) {
      EXPECT_TRUE(cv::checkRange(*m, true, nullptr, 0.0, 1.0 + 1e-6)) << "coverage outside [0, 1]";
    }
  }
  // Inside the object itself: every primary ray starts inside the cube.
  const auto in_object =
      RenderDifferential(scene, ok, rays, LookAt({0.0, 0.0, 0.1}, {0, 1, 0.1}), RenderParams{});
  EXPECT_EQ(in_object.stats.pixels_traced, in_object.stats.pixels);
  EXPECT_TRUE(cv::checkRange(in_object.added));
  EXPECT_TRUE(cv::checkRange(in_object.M, true, nullptr, 0.0, 1.0 + 1e-6));
  // A field that answers NaN or Inf everywhere: no NaN reaches the image, every query counts
  // as missing.
  const FunctionRadiance bad([](const Eigen::Vector3f& x) {
    return x.x() > 0 ? Eigen::Vector3f::Constant(NAN) : Eigen::Vector3f::Constant(INFINITY);
  });
  const auto img =
      RenderDifferential(scene, bad, rays, LookAt({0, -1.5, 1}, {0, 0, 0.1}), RenderParams{});
  EXPECT_TRUE(cv::checkRange(img.added));
  EXPECT_EQ(img.stats.missing_queries, img.stats.distant_queries);
  EXPECT_GT(img.stats.distant_queries, 0u);
}

TEST(HdrFit, DegenerateObservationsGiveABoundedFiniteAnswer) {
  std::vector<HdrObservation> dark(
      50,
      HdrObservation{Eigen::Vector3f::Zero(), Eigen::Vector3f::Zero(), Eigen::Vector3f::Zero()});
  const HdrFitResult r = FitRhoAlpha(dark, HdrFitParams{}, true);
  EXPECT_TRUE(r.rho.allFinite());
  EXPECT_GE(r.rho.minCoeff(), 0.0f);
  EXPECT_LE(r.rho.maxCoeff(), 1.0f);
  EXPECT_FALSE(r.alpha_identified);
  // Huge irradiance against a dim background: rho goes to its floor, alpha stays in bounds.
  std::vector<HdrObservation> stiff(
      50, HdrObservation{Eigen::Vector3f::Constant(0.01f), Eigen::Vector3f::Constant(1e6f),
                         Eigen::Vector3f::Constant(1e3f)});
  HdrFitParams p;
  const HdrFitResult s = FitRhoAlpha(stiff, p, true);
  EXPECT_TRUE(s.rho.allFinite());
  EXPECT_LT(s.rho.maxCoeff(), 1e-6f);
  EXPECT_GE(s.alpha_loss, 1.0f - p.tau_max - 1e-6f);
  EXPECT_LE(s.alpha_loss, p.alpha_max + 1e-6f);
}

TEST(HdrFit, RecoversRhoAndAlphaLoss) {
  std::mt19937 gen(5);
  std::uniform_real_distribution<float> U(0, 1);
  std::normal_distribution<float> noise(0, 0.003f);
  const Eigen::Vector3f rho(0.6f, 0.45f, 0.3f);
  const float alpha = 2.5f;
  std::vector<HdrObservation> obs;
  for (int i = 0; i < 300; ++i) {
    HdrObservation o;
    o.A = Eigen::Vector3f(U(gen), U(gen), U(gen)) * 0.5f + Eigen::Vector3f::Constant(0.1f);
    o.B = Eigen::Vector3f::Constant(0.05f + 0.2f * U(gen));  // the lamp's share of the view
    o.I_B =
        rho.cwiseProduct(o.A + alpha * o.B) + Eigen::Vector3f(noise(gen), noise(gen), noise(gen));
    if (i % 20 == 0) o.I_B *= 3.0f;  // outliers: the L1 fit shrugs them off
    obs.push_back(o);
  }
  HdrFitParams p;
  const HdrFitResult r = FitRhoAlpha(obs, p, true);
  EXPECT_TRUE(r.alpha_identified);
  EXPECT_NEAR(r.alpha_loss, alpha, 0.05f);
  EXPECT_LT((r.rho - rho).cwiseAbs().maxCoeff(), 0.01f);
  // Without saturated models B = 0: alpha_loss stays at its floor, rho is still recovered.
  for (auto& o : obs) {
    o.I_B = rho.cwiseProduct(o.A);
    o.B.setZero();
  }
  const HdrFitResult r2 = FitRhoAlpha(obs, p, true);
  EXPECT_FALSE(r2.alpha_identified);
  EXPECT_LT((r2.rho - rho).cwiseAbs().maxCoeff(), 1e-3f);
  EXPECT_THROW(FitRhoAlpha({}, p, true), std::invalid_argument);
}

double Rmse(const cv::Mat& a, const cv::Mat& b, const cv::Mat& mask) {
  double s = 0;
  size_t n = 0;
  for (int v = 0; v < a.rows; ++v) {
    for (int u = 0; u < a.cols; ++u) {
      if (!mask.at<uint8_t>(v, u)) continue;
      const cv::Vec3f d = a.at<cv::Vec3f>(v, u) - b.at<cv::Vec3f>(v, u);
      s += d.dot(d);
      n += 3;
    }
  }
  return std::sqrt(s / std::max<size_t>(1, n));
}

TEST(Denoiser, LowersTheErrorAgainstAConvergedReference) {
  const auto reference = Occluder(0.8f, 1024);
  const auto noisy = Occluder(0.8f, 2);
  cv::Mat mask = (noisy.a > 0);
  const double before = Rmse(noisy.added, reference.added, mask);
  ATrousParams ap;
  ap.focal_px = 80;
  const cv::Mat filtered = ATrousFilter(noisy.added, noisy, ap);
  const double after = Rmse(filtered, reference.added, mask);
  EXPECT_LT(after, 0.6 * before) << "a-trous: " << before << " -> " << after;
  std::cout << "rmse: noisy " << before << ", a-trous " << after << "\n";
  // Temporal accumulation over a static camera: new numbers each frame.
  core::Material m;
  m.albedo = Eigen::Vector3f::Constant(0.8f);
  const ArScene scene(Room(), {Object(Cube({-0.15f, -0.15f, 0}, {0.15f, 0.15f, 0.3f}), m)}, 1.6);
  const FunctionRadiance field(OneSided);
  const geometry::PixelRayTable rays(Intrinsics());
  const Eigen::Isometry3d T = LookAt({0, -1.2, 1.2}, {0, 0, 0});
  TemporalAccumulator acc;
  cv::Mat accumulated;
  for (int f = 0; f < 12; ++f) {
    RenderParams p;
    p.spp = 2;
    p.rho = Eigen::Vector3f::Constant(0.6f);
    p.frame = static_cast<uint64_t>(f);
    const auto img = RenderDifferential(scene, field, rays, T, p);
    accumulated = acc.Accumulate(img.added, img, Intrinsics(), T);
  }
  EXPECT_GT(acc.last_reuse(), 0.95);
  const double temporal = Rmse(accumulated, reference.added, mask);
  EXPECT_LT(temporal, 0.6 * before) << "temporal: " << before << " -> " << temporal;
  std::cout << "rmse: temporal (12 frames) " << temporal << "\n";
}

// The a-trous filter's definition, pixel by pixel with bounds tests (Dammertz et al. 2010, as
// denoiser.h states it): the reference the vector kernels must match.
cv::Mat ATrousByDefinition(const cv::Mat& signal, const DifferentialImage& g, const ATrousParams& p,
                           const std::vector<bool>& skip, const cv::Mat* known_var) {
  const int w = signal.cols, h = signal.rows;
  const auto active = [&](int v, int u) {
    return g.M.at<float>(v, u) > 0 || g.a.at<float>(v, u) > 0;
  };
  const auto id = [&](int v, int u) { return g.object_id.at<int32_t>(v, u); };
  const auto lum = [](const cv::Vec3f& c) {
    return 0.0722f * c[0] + 0.7152f * c[1] + 0.2126f * c[2];
  };
  cv::Mat var(h, w, CV_32FC1, cv::Scalar(0));
  for (int v = 0; v < h; ++v) {
    for (int u = 0; u < w; ++u) {
      if (!active(v, u)) continue;
      double s1 = 0, s2 = 0, known = 0;
      int n = 0, nk = 0;
      for (int vv = v - 2; vv <= v + 2; ++vv) {
        for (int uu = u - 2; uu <= u + 2; ++uu) {
          if (vv < 0 || uu < 0 || vv >= h || uu >= w || !active(vv, uu) || id(vv, uu) != id(v, u))
            continue;
          const double l = lum(signal.at<cv::Vec3f>(vv, uu));
          s1 += l, s2 += l * l, ++n;
          const float vq = known_var ? known_var->at<float>(vv, uu) : -1.0f;
          if (vq >= 0) known += vq, ++nk;
        }
      }
      var.at<float>(v, u) = static_cast<float>(
          nk > 0 ? known / nk : (n > 1 ? std::max(0.0, (s2 - s1 * s1 / n) / (n - 1)) : 0.0));
    }
  }
  const float b3[5] = {1.0f / 16, 1.0f / 4, 3.0f / 8, 1.0f / 4, 1.0f / 16};
  cv::Mat cur = signal.clone(), next = signal.clone(), var_next = var.clone();
  for (int it = 0; it < p.iterations; ++it) {
    const int step = 1 << it;
    for (int v = 0; v < h; ++v) {
      for (int u = 0; u < w; ++u) {
        const int k = id(v, u);
        if (!active(v, u) || (k >= 0 && k < static_cast<int>(skip.size()) && skip[k])) continue;
        const cv::Vec3f cp = cur.at<cv::Vec3f>(v, u);
        const float sc = p.sigma_color * std::sqrt(var.at<float>(v, u)) + 1e-6f;
        const float spacing =
            std::max(1e-6f, step * g.depth_m.at<float>(v, u) / p.focal_px) * p.sigma_position;
        cv::Vec3f acc(0, 0, 0);
        float wsum = 0, vsum = 0;
        for (int j = -2; j <= 2; ++j) {
          for (int i = -2; i <= 2; ++i) {
            const int vv = v + j * step, uu = u + i * step;
            if (vv < 0 || vv >= h || uu < 0 || uu >= w || !active(vv, uu) || id(vv, uu) != k)
              continue;
            const cv::Vec3f cq = cur.at<cv::Vec3f>(vv, uu);
            const float dc = lum(cp - cq);
            const cv::Vec3f dn =
                g.normal_world.at<cv::Vec3f>(v, u) - g.normal_world.at<cv::Vec3f>(vv, uu);
            const cv::Vec3f dx =
                g.position_world.at<cv::Vec3f>(v, u) - g.position_world.at<cv::Vec3f>(vv, uu);
            const float dist =
                std::sqrt(dx.dot(dx)) / (spacing * std::max(std::abs(i), std::abs(j)) + 1e-9f);
            const float wgt =
                b3[i + 2] * b3[j + 2] *
                std::exp(-dc * dc / (sc * sc) - dn.dot(dn) / (p.sigma_normal * p.sigma_normal) -
                         (i || j ? dist * dist : 0.0f));
            acc += wgt * cq;
            wsum += wgt;
            vsum += wgt * wgt * var.at<float>(vv, uu);
          }
        }
        next.at<cv::Vec3f>(v, u) = wsum > 0 ? acc / wsum : cp;
        var_next.at<float>(v, u) = wsum > 0 ? vsum / (wsum * wsum) : var.at<float>(v, u);
      }
    }
    std::swap(cur, next);
    std::swap(var, var_next);
  }
  return cur;
}

// Four surfaces (the room and three objects, one of them skipped), holes, an object that runs
// off the image's edge, noise, and a variance known on part of it: every vector kernel gives the
// definition's answer, for a box whose width is no multiple of the lanes, and for
// passes whose taps reach past the whole box.
TEST(Denoiser, TheVectorKernelsComputeTheFiltersDefinition) {
  const int w = 83, h = 47;
  DifferentialImage g;
  g.M = cv::Mat(h, w, CV_32FC1, cv::Scalar(0));
  g.a = cv::Mat(h, w, CV_32FC1, cv::Scalar(0));
  g.normal_world = cv::Mat(h, w, CV_32FC3, cv::Scalar(0, 0, 0));
  g.position_world = cv::Mat(h, w, CV_32FC3, cv::Scalar(0, 0, 0));
  g.depth_m = cv::Mat(h, w, CV_32FC1, cv::Scalar(0));
  g.object_id = cv::Mat(h, w, CV_32SC1, cv::Scalar(-2));
  cv::Mat signal(h, w, CV_32FC3, cv::Scalar(0, 0, 0)), known(h, w, CV_32FC1, cv::Scalar(-1));
  std::mt19937 rng(7);
  std::normal_distribution<float> noise(0.0f, 1.0f);
  for (int v = 0; v < h; ++v) {
    for (int u = 0; u < w; ++u) {
      const bool room = u > 5 && v > 3 && (u - 40) * (u - 40) + (v - 20) * (v - 20) < 900;
      const bool cube = u >= 30 && u < 52 && v >= 10 && v < 30;  // object 0
      const bool edge = u >= 70 && v >= 30;                      // object 1, to the image's edge
      const bool patch = u >= 12 && u < 20 && v >= 8 && v < 16;  // object 2 (skipped)
      if (!(room || cube || edge || patch) || (u * 7 + v * 3) % 23 == 0) continue;  // holes
      const int id = patch ? 2 : edge ? 1 : cube ? 0 : -1;
      g.object_id.at<int32_t>(v, u) = id;
      (id >= 0 ? g.M : g.a).at<float>(v, u) = 1.0f;
      const float z = 1.5f + 0.01f * u + 0.005f * v;
      g.depth_m.at<float>(v, u) = z;
      g.position_world.at<cv::Vec3f>(v, u) = {0.002f * u * z, 0.002f * v * z, z};
      const float tilt = id == 0 ? 0.02f * (u - 41) : 0.0f;
      g.normal_world.at<cv::Vec3f>(v, u) = cv::normalize(cv::Vec3f(tilt, 0.1f, -1.0f));
      const float base = id == 0 ? 2.0f + 0.05f * u : 0.5f + 0.01f * v;
      signal.at<cv::Vec3f>(v, u) = {base + 0.3f * noise(rng), base + 0.2f * noise(rng),
                                    0.7f * base + 0.1f * noise(rng)};
      if (u % 3 == 0) known.at<float>(v, u) = 0.04f;
    }
  }
  const std::vector<bool> skip = {false, false, true};
  std::vector<int> lanes = {4};
  if (ATrousWidestLanes() == 8) lanes.push_back(8);
  for (const int iterations : {5, 8}) {
    ATrousParams p;
    p.iterations = iterations;
    p.focal_px = 120;
    for (const cv::Mat* var : std::vector<const cv::Mat*>{nullptr, &known}) {
      const cv::Mat want = ATrousByDefinition(signal, g, p, skip, var);
      for (const int l : lanes) {
        const cv::Mat got = ATrousFilterInLanes(l, signal, g, p, skip, var);
        double worst = 0, moved = 0;
        for (int v = 0; v < h; ++v) {
          for (int u = 0; u < w; ++u) {
            const cv::Vec3f d = got.at<cv::Vec3f>(v, u) - want.at<cv::Vec3f>(v, u);
            const cv::Vec3f m = want.at<cv::Vec3f>(v, u) - signal.at<cv::Vec3f>(v, u);
            for (int c = 0; c < 3; ++c) {
              worst =
                  std::max(worst, std::abs(d[c]) / (1.0 + std::abs(want.at<cv::Vec3f>(v, u)[c])));
              moved = std::max(moved, static_cast<double>(std::abs(m[c])));
            }
          }
        }
        EXPECT_LT(worst, 2e-5) << l << " lanes, " << iterations << " passes"
                               << (var ? ", variance given" : "");
        EXPECT_GT(moved, 0.1) << "the filter changed nothing: the comparison would be empty";
      }
    }
  }
  EXPECT_THROW(ATrousFilterInLanes(3, signal, g, ATrousParams{}, skip), std::invalid_argument);
}

// What a mirror or glossy object shows moves with the view, so history from another viewpoint
// must not be blended into it; a diffuse object's may. Reuse is read off the output: the first
// frame's signal is marked by an offset, so a pixel that reused nothing is the new frame's value
// exactly and one that did is not.
TEST(Denoiser, TemporalReuseFollowsWhatEachMaterialShowsFromTheNewView) {
  core::Material mirror, diffuse;
  mirror.type = core::MaterialType::kMirror;
  mirror.albedo = Eigen::Vector3f::Constant(0.9f);
  diffuse.albedo = Eigen::Vector3f::Constant(0.8f);
  const ArScene scene(Room(),
                      {Object(Cube({-0.45f, -0.15f, 0}, {-0.15f, 0.15f, 0.3f}), mirror),
                       Object(Cube({0.15f, -0.15f, 0}, {0.45f, 0.15f, 0.3f}), diffuse)},
                      1.6);
  const FunctionRadiance field(OneSided);
  const geometry::PixelRayTable rays(Intrinsics());
  auto render = [&](const Eigen::Isometry3d& T, uint64_t frame) {
    RenderParams p;
    p.spp = 2;
    p.rho = Eigen::Vector3f::Constant(0.6f);
    p.frame = frame;
    return RenderDifferential(scene, field, rays, T, p);
  };
  // Fraction of object k's pixels whose output is not the new frame's own value.
  auto reused = [](const cv::Mat& out, const DifferentialImage& img, int k) {
    size_t n = 0, blended = 0;
    for (int v = 0; v < out.rows; ++v) {
      for (int u = 0; u < out.cols; ++u) {
        if (img.object_id.at<int32_t>(v, u) != k) continue;
        ++n;
        blended += out.at<cv::Vec3f>(v, u) != img.added.at<cv::Vec3f>(v, u);
      }
    }
    EXPECT_GT(n, 100u) << "object " << k << " barely in view";
    return static_cast<double>(blended) / std::max<size_t>(1, n);
  };
  const Eigen::Isometry3d T0 = LookAt({0, -1.2, 1.2}, {0, 0, 0.1});
  const Eigen::Isometry3d moved = LookAt({0.12, -1.2, 1.2}, {0, 0, 0.1});  // about 4 degrees
  const Eigen::Isometry3d nudged = LookAt({0.005, -1.2, 1.2}, {0, 0, 0.1});
  {
    TemporalAccumulator acc;
    const auto a = render(T0, 0), b = render(moved, 1);
    acc.Accumulate(a.added + cv::Scalar::all(1.0), a, Intrinsics(), T0, {0.0f, 180.0f});
    const cv::Mat out = acc.Accumulate(b.added, b, Intrinsics(), moved, {0.0f, 180.0f});
    EXPECT_EQ(reused(out, b, 0), 0.0) << "the mirror blended another view's reflection";
    EXPECT_GT(reused(out, b, 1), 0.5) << "the diffuse object lost its history";
  }
  for (const auto& [T, expect_reuse] : {std::pair{moved, false}, std::pair{nudged, true}}) {
    TemporalAccumulator acc;
    const auto a = render(T0, 0), b = render(T, 1);
    // Object 0 read as glossy.
    acc.Accumulate(a.added + cv::Scalar::all(1.0), a, Intrinsics(), T0, {2.0f, 180.0f});
    const cv::Mat out = acc.Accumulate(b.added, b, Intrinsics(), T, {2.0f, 180.0f});
    if (expect_reuse) {
      EXPECT_GT(reused(out, b, 0), 0.5) << "a glossy object seen from the same place";
    } else {
      EXPECT_EQ(reused(out, b, 0), 0.0) << "a glossy object seen from 4 degrees away";
    }
  }
}

TEST(VirtualSceneFile, ErrorsNameTheFileTheObjectAndTheField) {
  const fs::path dir = fs::temp_directory_path() / "relume_scene_file_test";
  fs::create_directories(dir);
  auto expect_error = [&](const std::string& text, const std::string& needle) {
    const fs::path p = dir / "s.yaml";
    std::ofstream(p) << text;
    try {
      LoadVirtualScene(p.string());
      ADD_FAILURE() << "no error for: " << text;
    } catch (const SceneFileError& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find(p.string()), std::string::npos) << e.what();
    }
  };
  expect_error("objects:\n  - name: a\n    primitive: {box: {}}\n    material: {type: velvet}\n",
               "material.type");
  expect_error("objects:\n  - name: a\n    material: {type: diffuse}\n", "'mesh' or 'primitive'");
  expect_error("objects:\n  - name: a\n    mesh: nothere.ply\n    material: {type: diffuse}\n",
               "nothere.ply");
  expect_error(
      "objects:\n  - name: a\n    primitive: {box: {}}\n    material: {type: glossy, "
      "roughness: 2}\n",
      "roughness");
  expect_error(
      "objects:\n  - name: a\n    primitive: {box: {}}\n    translation_m: [1, 2]\n    "
      "material: {type: diffuse}\n",
      "translation_m");
  EXPECT_THROW(LoadVirtualScene((dir / "missing.yaml").string()), SceneFileError);
  const auto objs =
      LoadVirtualScene(std::string(RELUME_SOURCE_DIR) + "/launch/default_scene/objects.yaml");
  ASSERT_EQ(objs.size(), 3u);
  EXPECT_EQ(objs[0].material.type, core::MaterialType::kMirror);
  EXPECT_NEAR(objs[1].world_from_object.translation().z(), 0.83, 1e-9);
}

TEST(VirtualSceneFile, MalformedJsonAndYamlOfTheWrongShapeNameTheFile) {
  const fs::path dir = fs::temp_directory_path() / "relume_scene_json_test";
  fs::create_directories(dir / "virtual");
  auto error = [&](const std::string& name, const std::string& text) -> std::string {
    const fs::path p = dir / name;
    std::ofstream(p) << text;
    try {
      LoadVirtualScene(p.string());
    } catch (const SceneFileError& e) {
      EXPECT_NE(std::string(e.what()).find(p.string()), std::string::npos) << e.what();
      return e.what();
    }
    return "(accepted)";
  };
  EXPECT_NE(error("a.json", "[{\"name\": \"x\", ").find("a.json"), std::string::npos);
  EXPECT_NE(error("b.json", "{\"objects\": 3}").find("b.json"), std::string::npos);
  EXPECT_NE(error("c.json", "[{\"name\": 7, \"mesh\": []}]").find("c.json"), std::string::npos);
  EXPECT_NE(error("d.yaml", "just a scalar").find("expected a map"), std::string::npos);
  // relume evaluate's first look at a dataset's objects.json.
  std::ofstream(dir / "virtual" / "objects.json") << "[{\"name\": ";
  try {
    eval::HasVirtualObjects(dir.string());
    ADD_FAILURE() << "accepted a truncated objects.json";
  } catch (const std::exception& e) {
    EXPECT_NE(std::string(e.what()).find((dir / "virtual" / "objects.json").string()),
              std::string::npos)
        << e.what();
    EXPECT_NE(std::string(e.what()).find("not valid JSON"), std::string::npos) << e.what();
  }
}

TEST(VirtualSceneFile, ReadsTheReferenceDatasetsObjectsJson) {
  const fs::path p = fs::path(RELUME_SHARED_DATA_DIR) / "room_a" / "virtual" / "objects.json";
  if (!fs::exists(p)) GTEST_SKIP() << "reference data not found at " << p;
  const auto objs = LoadVirtualScene(p.string());
  ASSERT_EQ(objs.size(), 3u);
  EXPECT_EQ(objs[0].material.type, core::MaterialType::kMirror);
  EXPECT_EQ(objs[1].material.type, core::MaterialType::kDiffuse);
  EXPECT_EQ(objs[2].material.type, core::MaterialType::kGlossy);
  EXPECT_FLOAT_EQ(objs[2].material.roughness, 0.25f);
  EXPECT_FLOAT_EQ(objs[2].material.metallic, 1.0f);
  EXPECT_GT(objs[1].mesh->triangles.size(), 10000u);
}

TEST(CornerNormals, SmoothOnASphereSharpOnACube) {
  const auto sphere = geometry::UvSphere({0, 0, 0}, 1.0f, 32);
  const auto n = CornerNormals(sphere, 60);
  for (size_t t = 0; t < sphere.triangles.size(); ++t) {
    for (int k = 0; k < 3; ++k) {
      const Eigen::Vector3f radial = sphere.vertices[sphere.triangles[t][k]].normalized();
      EXPECT_GT(n[3 * t + k].dot(radial), 0.995f);
    }
  }
  const auto cube = Cube({0, 0, 0}, {1, 1, 1});
  const auto c = CornerNormals(cube, 60);
  for (size_t t = 0; t < cube.triangles.size(); ++t) {
    const auto& tri = cube.triangles[t];
    const Eigen::Vector3f face = (cube.vertices[tri[1]] - cube.vertices[tri[0]])
                                     .cross(cube.vertices[tri[2]] - cube.vertices[tri[0]])
                                     .normalized();
    for (int k = 0; k < 3; ++k) EXPECT_GT(c[3 * t + k].dot(face), 0.9999f);
  }
}

}  // namespace
}  // namespace relume::render
