// Emitters in the AR renderer, against closed forms: the direct light of a rectangular area
// light on a plane (next-event estimation with MIS), the shadow of a black occluder in its
// umbra, and that a scene without emitters casts no light-sample ray.

#include <cmath>
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>

#include "lib/core/param_error.h"
#include "lib/eval/eval_views.h"
#include "lib/eval/true_emitters.h"
#include "lib/geometry/primitive_meshes.h"
#include "lib/illum/emitter_fit.h"
#include "lib/render/differential_renderer.h"
#include "lib/render/emitter_sampler.h"

namespace relume::render {
namespace {

class ConstantRadiance final : public DistantRadiance {
 public:
  explicit ConstantRadiance(Eigen::Vector3f L) : L_(L) {}
  bool Radiance(const Eigen::Vector3f&, const Eigen::Vector3f&, const Eigen::Vector3f&,
                Eigen::Vector3f* L) const override {
    *L = L_;
    return true;
  }

 private:
  Eigen::Vector3f L_;
};

// A 4 x 4 x 2.5 m room, faces inward, with a square emitter of half-width a centred under the
// ceiling at z = h_e: its two triangles are the mesh's last.
struct LitRoom {
  std::shared_ptr<core::TriangleMesh> mesh = std::make_shared<core::TriangleMesh>();
  std::shared_ptr<core::EmitterSet> set = std::make_shared<core::EmitterSet>();
  float a, h_e;
  Eigen::Vector3f L;
};

LitRoom MakeLitRoom(float a, float h_e, const Eigen::Vector3f& L) {
  LitRoom r;
  r.a = a;
  r.h_e = h_e;
  r.L = L;
  geometry::AddBox(r.mesh.get(), {-2, -2, 0}, {2, 2, 2.5});
  for (auto& t : r.mesh->triangles) std::swap(t[1], t[2]);
  const int base = static_cast<int>(r.mesh->vertices.size());
  for (const auto& v : {Eigen::Vector3f(-a, -a, h_e), Eigen::Vector3f(a, -a, h_e),
                        Eigen::Vector3f(a, a, h_e), Eigen::Vector3f(-a, a, h_e)}) {
    r.mesh->vertices.push_back(v);
  }
  r.mesh->triangles.push_back({base, base + 1, base + 2});
  r.mesh->triangles.push_back({base, base + 2, base + 3});
  core::Emitter e;
  e.triangles = {static_cast<uint32_t>(r.mesh->triangles.size() - 2),
                 static_cast<uint32_t>(r.mesh->triangles.size() - 1)};
  e.area_m2 = 4 * a * a;
  e.normal_world = -Eigen::Vector3f::UnitZ();
  e.centroid_world = Eigen::Vector3f(0, 0, h_e);
  e.radiance_rgb = L;
  e.identified = true;
  r.set->emitters.push_back(e);
  r.set->triangle_emitter.assign(r.mesh->triangles.size(), -1);
  for (uint32_t t : e.triangles) r.set->triangle_emitter[t] = 0;
  r.set->triangle_rho.assign(r.mesh->triangles.size(), Eigen::Vector3f::Constant(NAN));
  return r;
}

// Irradiance at height z below a parallel rectangle [x0, x1] x [y0, y1] at height h_e, of
// radiance L, at (px, py): pi L times the form factor, summed over the four rectangles with a
// corner above the point (the classic closed form for a corner rectangle).
double CornerFactor(double a, double b, double h) {
  if (a == 0 || b == 0) return 0;
  const double s = a > 0 ? 1 : -1, t = b > 0 ? 1 : -1;
  a = std::abs(a), b = std::abs(b);
  const double A = std::sqrt(a * a + h * h), B = std::sqrt(b * b + h * h);
  return s * t * (a / A * std::atan(b / A) + b / B * std::atan(a / B)) / (2 * M_PI);
}
double Irradiance(double L, double x0, double x1, double y0, double y1, double h, double px,
                  double py) {
  const double F = CornerFactor(x1 - px, y1 - py, h) - CornerFactor(x0 - px, y1 - py, h) -
                   CornerFactor(x1 - px, y0 - py, h) + CornerFactor(x0 - px, y0 - py, h);
  return M_PI * L * F;
}

core::CameraIntrinsics Intrinsics(int w, int h, double f) {
  return {w, h, f, f, (w - 1) / 2.0, (h - 1) / 2.0, {}};
}

// Straight down from above: the image is the floor, x right, y towards the image's top.
Eigen::Isometry3d LookDown(double height) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() << 1, 0, 0, 0, -1, 0, 0, 0, -1;
  T.translation() = Eigen::Vector3d(0, 0, height);
  return T;
}

core::VirtualObject Plate(float half, float z, float albedo) {
  core::TriangleMesh m;
  geometry::AddBox(&m, {-half, -half, z}, {half, half, z + 0.01f});
  core::VirtualObject o;
  o.name = "plate";
  o.mesh = std::make_shared<const core::TriangleMesh>(std::move(m));
  o.material.albedo = Eigen::Vector3f::Constant(albedo);
  return o;
}

TEST(NextEventEstimation, DirectLightOnAPlaneMatchesTheAnalyticIrradiance) {
  const LitRoom room = MakeLitRoom(0.3f, 2.4f, Eigen::Vector3f(10, 8, 6));
  // A diffuse virtual plate on the floor, in a black room: its radiance is rho / pi E(x).
  const float rho = 0.7f, top = 0.51f;
  const ArScene scene(room.mesh, {Plate(0.8f, 0.5f, rho)}, 0.1);
  const EmitterSampler emitters(*room.mesh, room.set);
  const ConstantRadiance black(Eigen::Vector3f::Zero());
  const core::CameraIntrinsics k = Intrinsics(48, 48, 40);
  const geometry::PixelRayTable rays(k);
  RenderParams p;
  p.spp = 64;
  p.jitter = false;
  const Eigen::Isometry3d T = LookDown(1.6);
  const DifferentialImage img = RenderDifferential(scene, black, rays, T, p, &emitters);
  double worst = 0;
  int checked = 0;
  for (int v = 4; v < 44; v += 4) {
    for (int u = 4; u < 44; u += 4) {
      ASSERT_EQ(img.M.at<float>(v, u), 1.0f);
      // The plate's top at this pixel.
      const double depth = 1.6 - top;
      const double px = (u - k.cx) / k.fx * depth, py = -(v - k.cy) / k.fy * depth;
      const cv::Vec3f got = img.added.at<cv::Vec3f>(v, u);
      for (int c = 0; c < 3; ++c) {
        const double E =
            Irradiance(room.L[c], -room.a, room.a, -room.a, room.a, room.h_e - top, px, py);
        const double want = rho / M_PI * E;
        const double rel = std::abs(got[2 - c] - want) / want;
        worst = std::max(worst, rel);
        EXPECT_LT(rel, 0.05) << "pixel (" << u << ", " << v << ") channel " << c << ": "
                             << got[2 - c] << " against " << want;
      }
      ++checked;
    }
  }
  EXPECT_GT(checked, 50);
  std::cout << "direct light, worst relative error at 64 spp: " << worst << "\n";
}

TEST(NextEventEstimation, ABlackOccluderDarkensTheFloorByTheAnalyticAmount) {
  const LitRoom room = MakeLitRoom(0.25f, 2.4f, Eigen::Vector3f(12, 12, 12));
  // A black plate 1 m above the floor, wide enough that the floor around the centre sees none of
  // the light: the floor (local, real, Lambertian rho) loses rho / pi E(x) there.
  const float rho = 0.6f;
  // A pebble on the floor, far out of view, brings the floor into the local region.
  core::VirtualObject pebble = Plate(0.05f, 0.0f, 0.0f);
  pebble.world_from_object.translation() = Eigen::Vector3d(1.8, 1.8, 0);
  const ArScene scene(room.mesh, {Plate(0.9f, 1.0f, 0.0f), pebble}, 0.1);
  const EmitterSampler emitters(*room.mesh, room.set);
  const ConstantRadiance black(Eigen::Vector3f::Zero());
  const core::CameraIntrinsics k = Intrinsics(32, 32, 40);
  const geometry::PixelRayTable rays(k);
  RenderParams p;
  p.spp = 16;
  p.rho = Eigen::Vector3f::Constant(rho);
  // The camera under the plate, looking down at the floor.
  const Eigen::Isometry3d T = LookDown(0.9);
  const DifferentialImage img = RenderDifferential(scene, black, rays, T, p, &emitters);
  int checked = 0;
  for (int v = 8; v < 24; v += 2) {
    for (int u = 8; u < 24; u += 2) {
      ASSERT_EQ(img.M.at<float>(v, u), 0.0f);
      ASSERT_EQ(img.a.at<float>(v, u), 1.0f);
      const double px = (u - k.cx) / k.fx * 0.9, py = -(v - k.cy) / k.fy * 0.9;
      const double E = Irradiance(12, -room.a, room.a, -room.a, room.a, room.h_e, px, py);
      const double want = -rho / M_PI * E;
      const double got = img.added.at<cv::Vec3f>(v, u)[1];
      EXPECT_NEAR(got, want, 0.04 * std::abs(want)) << "pixel (" << u << ", " << v << ")";
      ++checked;
    }
  }
  EXPECT_GT(checked, 30);
}

TEST(NextEventEstimation, ASceneWithoutEmittersCastsNoLightSampleRay) {
  const LitRoom room = MakeLitRoom(0.25f, 2.4f, Eigen::Vector3f(12, 12, 12));
  const ArScene scene(room.mesh, {Plate(0.5f, 0.6f, 0.5f)}, 0.3);
  const ConstantRadiance grey(Eigen::Vector3f::Constant(0.4f));
  const core::CameraIntrinsics k = Intrinsics(32, 32, 30);
  const geometry::PixelRayTable rays(k);
  RenderParams p;
  p.spp = 4;
  const Eigen::Isometry3d T = LookDown(1.8);
  const EmitterSampler none(*room.mesh, std::make_shared<core::EmitterSet>());
  const DifferentialImage without = RenderDifferential(scene, grey, rays, T, p);
  const DifferentialImage with_empty = RenderDifferential(scene, grey, rays, T, p, &none);
  const EmitterSampler lit(*room.mesh, room.set);
  const DifferentialImage with_lit = RenderDifferential(scene, grey, rays, T, p, &lit);
  EXPECT_EQ(without.stats.shadow_rays, 0u);
  EXPECT_EQ(with_empty.stats.shadow_rays, 0u);
  EXPECT_EQ(with_empty.stats.rays, without.stats.rays);
  EXPECT_EQ(cv::norm(with_empty.added, without.added, cv::NORM_INF), 0.0);
  EXPECT_GT(with_lit.stats.shadow_rays, 0u) << "the check above could not fail";
}

TEST(TrueEmitters, OracleTakesTheRadianceOfTheRectangleTheFittedEmitterLiesOn) {
  const std::filesystem::path dir = std::filesystem::temp_directory_path() / "relume_true_emitters";
  std::filesystem::create_directories(dir);
  std::ofstream(dir / "meta.json")
      << R"({"emitters": [{"name": "lamp", "center_m": [0, 0, 2.5], "extent_m": [0.5, 0.5, 0],
             "radiance_rgb": [20, 18, 15]}]})";
  core::EmitterSet fitted;
  fitted.emitters.resize(2);
  fitted.emitters[0].centroid_world = {0.1f, -0.1f, 2.5f};  // on the lamp
  fitted.emitters[1].centroid_world = {1.5f, 0.0f, 2.5f};   // elsewhere: kept as fitted
  fitted.emitters[1].radiance_rgb = {3, 3, 3};
  size_t matched = 0;
  const core::EmitterSet oracle =
      eval::WithTrueRadiance(fitted, eval::LoadTrueEmitters(dir.string()), 0.1f, &matched);
  EXPECT_EQ(matched, 1u);
  EXPECT_EQ(oracle.emitters[0].radiance_rgb, Eigen::Vector3f(20, 18, 15));
  EXPECT_TRUE(oracle.emitters[0].identified);
  EXPECT_EQ(oracle.emitters[1].radiance_rgb, Eigen::Vector3f(3, 3, 3));
  // A malformed entry is an error naming the file and the field.
  std::ofstream(dir / "meta.json") << R"({"emitters": [{"center_m": [0, 0], "extent_m": [1, 1, 0],
                                         "radiance_rgb": [1, 1, 1]}]})";
  try {
    eval::LoadTrueEmitters(dir.string());
    FAIL() << "no error";
  } catch (const eval::EvalDataError& e) {
    EXPECT_NE(std::string(e.what()).find("meta.json"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("center_m"), std::string::npos) << e.what();
  }
}

// The fit's parameters are refused by name: the unseen-light scale's, and a ray count the fit
// could not hold (it keeps every ray's hit to ask the field in cell order).
TEST(EmitterFitParams, UnusableValuesAreRefusedByName) {
  auto name_of = [](illum::EmitterFitParams p) -> std::string {
    try {
      illum::Validate(p);
    } catch (const core::ParamError& e) {
      return e.name();
    }
    return "";
  };
  EXPECT_EQ(name_of({}), "");
  illum::EmitterFitParams p;
  p.min_unseen_share = 1.5;
  EXPECT_EQ(name_of(p), "min_unseen_share");
  p = {};
  p.min_unseen_share = std::nan("");
  EXPECT_EQ(name_of(p), "min_unseen_share");
  p = {};
  p.max_unseen_scale = 0;
  EXPECT_EQ(name_of(p), "max_unseen_scale");
  p.max_unseen_scale = INFINITY;
  EXPECT_EQ(name_of(p), "max_unseen_scale");
  p = {};
  p.points = 100000;
  p.irradiance_rays = 1024;
  EXPECT_EQ(name_of(p), "irradiance_rays");
  p.irradiance_rays = 64;  // 6.4 million rays: held
  EXPECT_EQ(name_of(p), "");
}

}  // namespace
}  // namespace relume::render
