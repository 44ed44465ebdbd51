// Ray-casting and mesh loading against analytic answers and a brute-force intersector.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>

#include <gtest/gtest.h>
#include <opencv2/calib3d.hpp>

#include "lib/core/sample_flags.h"
#include "lib/geometry/embree_scene.h"
#include "lib/geometry/frame_sampler.h"
#include "lib/geometry/mesh_io.h"
#include "lib/geometry/motion.h"
#include "lib/geometry/pixel_rays.h"
#include "lib/geometry/surface_sampler.h"
#include "lib/illum/illumination_learner.h"
#include "lib/illum/sample_batch_view.h"
#include "lib/io/color_linearizer.h"
#include "tests/geometry/scenes.h"

namespace relume::geometry {
namespace {

namespace fs = std::filesystem;
using test::AddBox;

std::shared_ptr<EmbreeScene> Scene(const core::TriangleMesh& m) {
  auto s = std::make_shared<EmbreeScene>(std::make_shared<const EmbreeDevice>());
  s->AddMesh(m);
  s->Commit();
  return s;
}

// Two triangles over the corners a, b, c, d, in order.
core::TriangleMesh Quad(const Eigen::Vector3f& a, const Eigen::Vector3f& b,
                        const Eigen::Vector3f& c, const Eigen::Vector3f& d) {
  core::TriangleMesh m;
  m.vertices = {a, b, c, d};
  m.triangles = {{0, 1, 2}, {0, 2, 3}};
  return m;
}
// A wall facing the camera 3 m down its axis.
core::TriangleMesh WallAt3m() {
  return Quad({-20, -20, 3}, {20, -20, 3}, {20, 20, 3}, {-20, 20, 3});
}
// A wall at 45 degrees to the optical axis, 2 m away in the image centre.
core::TriangleMesh Ramp45() {
  return Quad({-20, -20, -18}, {20, -20, 22}, {20, 20, 22}, {-20, 20, -18});
}

double AngleRad(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::atan2(a.cross(b).norm(), a.dot(b));
}

// Moller-Trumbore in double over every triangle: the independent answer.
struct BruteHit {
  double t = INFINITY;
  Eigen::Vector3d n;
};
BruteHit BruteForce(const core::TriangleMesh& m, const Eigen::Vector3d& o,
                    const Eigen::Vector3d& d) {
  BruteHit best;
  for (const auto& tri : m.triangles) {
    const Eigen::Vector3d a = m.vertices[tri[0]].cast<double>(),
                          b = m.vertices[tri[1]].cast<double>(),
                          c = m.vertices[tri[2]].cast<double>();
    const Eigen::Vector3d e1 = b - a, e2 = c - a, p = d.cross(e2);
    const double det = e1.dot(p);
    if (std::abs(det) < 1e-15) continue;
    const Eigen::Vector3d s = o - a;
    const double u = s.dot(p) / det;
    const Eigen::Vector3d q = s.cross(e1);
    const double v = d.dot(q) / det, t = e2.dot(q) / det;
    if (u < 0 || v < 0 || u + v > 1 || t <= 1e-9 || t >= best.t) continue;
    best.t = t;
    best.n = e1.cross(e2).normalized();
  }
  return best;
}

core::CameraIntrinsics Vga() {
  return {640, 480, 500.0, 500.0, 319.5, 239.5, {}};
}

TEST(Motion, ScalingAMotionFollowsItsAxisAndItsTranslation) {
  Eigen::Isometry3d M = Eigen::Isometry3d::Identity();
  M.linear() = Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 2).normalized()).toRotationMatrix();
  M.translation() = Eigen::Vector3d(0.02, -0.01, 0.005);
  EXPECT_TRUE(geometry::ScaleMotion(M, 1).isApprox(M, 1e-12));
  EXPECT_TRUE(geometry::ScaleMotion(M, 0).isApprox(Eigen::Isometry3d::Identity(), 1e-12));
  const Eigen::Isometry3d back = geometry::ScaleMotion(M, -0.5);
  EXPECT_NEAR(Eigen::AngleAxisd(back.linear()).angle(), 0.15, 1e-12);
  EXPECT_TRUE(
      (Eigen::AngleAxisd(back.linear()).axis() + Eigen::Vector3d(1, 2, 2).normalized()).norm() <
      1e-9);
  EXPECT_TRUE(back.translation().isApprox(-0.5 * M.translation(), 1e-12));
  // A pure turn, halved twice over, is the turn again.
  Eigen::Isometry3d turn = Eigen::Isometry3d::Identity();
  turn.linear() = M.linear();
  const Eigen::Isometry3d half = geometry::ScaleMotion(turn, 0.5);
  EXPECT_TRUE((half * half).isApprox(turn, 1e-12));
  EXPECT_TRUE(geometry::ScaleMotion(M, NAN).isApprox(Eigen::Isometry3d::Identity()));
}

TEST(RayCast, PlaneMatchesTheClosedForm) {
  core::TriangleMesh plane;
  plane.vertices = {{-50, -50, 2}, {50, -50, 2}, {50, 50, 2}, {-50, 50, 2}};
  plane.triangles = {{0, 1, 2}, {0, 2, 3}};
  auto scene = Scene(plane);
  PixelRayTable table(Vga());
  // Camera at (0.3, -0.2, 0) looking along +z, the plane 2 m ahead.
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translation() = Eigen::Vector3d(0.3, -0.2, 0.0);
  std::vector<uint32_t> pixels;
  for (uint32_t i = 0; i < 640 * 480; i += 97) pixels.push_back(i);
  std::vector<Ray> rays;
  std::vector<Hit> hits;
  CastPixelRays(*scene, table, T, pixels, &rays, &hits);
  for (size_t i = 0; i < pixels.size(); ++i) {
    ASSERT_TRUE(hits[i].valid());
    const int u = pixels[i] % 640, v = pixels[i] / 640;
    // Closed form: depth 2, x = 2 (u - cx) / fx + 0.3.
    const Eigen::Vector3d expected(0.3 + 2.0 * (u - 319.5) / 500.0,
                                   -0.2 + 2.0 * (v - 239.5) / 500.0, 2.0);
    const Eigen::Vector3d got = (rays[i].origin + hits[i].t * rays[i].direction).cast<double>();
    EXPECT_LT((got - expected).norm(), 1e-4) << "pixel " << u << "," << v;
    EXPECT_NEAR(hits[i].t, 2.0, 1e-5) << "t is the depth along the optical axis";
    EXPECT_LT(std::abs(std::abs(hits[i].Ng.z()) - 1.0), 1e-7);
  }
}

TEST(RayCast, BoxMatchesBruteForce) {
  core::TriangleMesh room = test::FurnishedRoom();
  auto scene = Scene(room);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> U(-1, 1);
  int checked = 0;
  for (int i = 0; i < 2000; ++i) {
    const Eigen::Vector3d o(0.5 * U(rng), 0.8 * U(rng), 1.2 + 0.5 * U(rng));
    const Eigen::Vector3d d = Eigen::Vector3d(U(rng), U(rng), U(rng)).normalized();
    const BruteHit want = BruteForce(room, o, d);
    const Hit got = scene->Intersect(Ray{o.cast<float>(), d.cast<float>()});
    ASSERT_EQ(got.valid(), std::isfinite(want.t));
    if (!got.valid()) continue;
    const Eigen::Vector3d x_got = o + static_cast<double>(got.t) * d, x_want = o + want.t * d;
    EXPECT_LT((x_got - x_want).norm(), 1e-4) << "ray " << i;
    EXPECT_LT(
        std::min(AngleRad(got.Ng.cast<double>(), want.n), AngleRad(-got.Ng.cast<double>(), want.n)),
        1e-4);
    ++checked;
  }
  EXPECT_GT(checked, 1900);
}

TEST(RayCast, AnalyticSphereIsExact) {
  auto scene = std::make_shared<EmbreeScene>(std::make_shared<const EmbreeDevice>());
  const Eigen::Vector3d c(0.2, -0.1, 3.0);
  const double r = 0.75;
  scene->AddSpheres({Eigen::Vector4f(c.x(), c.y(), c.z(), r)});
  scene->Commit();
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> U(-0.2, 0.2);
  for (int i = 0; i < 500; ++i) {
    const Eigen::Vector3d o(0, 0, 0);
    const Eigen::Vector3d d = (c + Eigen::Vector3d(U(rng), U(rng), 0) * 3.5 - o).normalized();
    // Closed form: smallest t with |o + t d - c| = r.
    const double b = d.dot(o - c), disc = b * b - ((o - c).squaredNorm() - r * r);
    const Hit h = scene->Intersect(Ray{o.cast<float>(), d.cast<float>()});
    if (disc < 0) {
      EXPECT_FALSE(h.valid());
      continue;
    }
    const double t = -b - std::sqrt(disc);
    ASSERT_TRUE(h.valid());
    const Eigen::Vector3d x = o + static_cast<double>(h.t) * d;
    EXPECT_LT((x - (o + t * d)).norm(), 1e-4);
    EXPECT_LT(AngleRad(h.Ng.cast<double>(), (o + t * d - c).normalized()), 1e-4);
  }
}

TEST(RayCast, TessellatedSphereMatchesBruteForceAndTheSphere) {
  const Eigen::Vector3f c(0, 0, 3);
  core::TriangleMesh sphere = test::UvSphere(c, 0.5f, 96);
  auto scene = Scene(sphere);
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> U(-0.12, 0.12);
  for (int i = 0; i < 300; ++i) {
    const Eigen::Vector3d d = Eigen::Vector3d(U(rng), U(rng), 1).normalized();
    const BruteHit want = BruteForce(sphere, Eigen::Vector3d::Zero(), d);
    const Hit got = scene->Intersect(Ray{Eigen::Vector3f::Zero(), d.cast<float>()});
    ASSERT_EQ(got.valid(), std::isfinite(want.t));
    if (!got.valid()) continue;
    EXPECT_NEAR(got.t, want.t, 1e-4);
    // And inside the true sphere by at most the sagitta of one grid step, r (1 - cos(pi / 48)).
    const double radius = (static_cast<double>(got.t) * d - c.cast<double>()).norm();
    EXPECT_LE(radius, 0.5 + 1e-5);
    EXPECT_GE(radius, 0.5 - 0.5 * (1 - std::cos(M_PI / 48)));
  }
}

TEST(PixelRays, DistortedRaysReprojectToPixelCentres) {
  core::CameraIntrinsics K{
      640, 480, 517.3, 516.5, 318.6, 255.3, {0.2624, -0.9531, -0.0054, 0.0026, 1.1633}};
  PixelRayTable table(K);
  std::vector<cv::Point3d> pts;
  std::vector<cv::Point2d> expected;
  for (int v = 20; v < 460; v += 37) {
    for (int u = 20; u < 620; u += 41) {
      const Eigen::Vector3f d = table.Direction(u, v);
      pts.emplace_back(d.x(), d.y(), d.z());
      expected.emplace_back(u, v);
    }
  }
  std::vector<cv::Point2d> projected;
  cv::Mat cam = (cv::Mat_<double>(3, 3) << K.fx, 0, K.cx, 0, K.fy, K.cy, 0, 0, 1);
  cv::projectPoints(pts, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), cam, K.distortion, projected);
  for (size_t i = 0; i < pts.size(); ++i) {
    EXPECT_LT(cv::norm(projected[i] - expected[i]), 2e-3) << "pixel " << expected[i];
  }
}

// Each array of a set, bit for bit (NaN included).
template <class V>
bool SameBits(const std::vector<V>& a, const std::vector<V>& b) {
  return a.size() == b.size() &&
         (a.empty() || std::memcmp(a.data(), b.data(), a.size() * sizeof(V)) == 0);
}

// Sampling into a set that held another frame (a larger one, with weights and every pixel hit)
// gives what a fresh set gets, field by field, and a pixel whose ray misses reads NaN.
TEST(SurfaceSampler, ASetWrittenOverGivesWhatAFreshOneGets) {
  auto scene = Scene(Quad({-1, -1, 3}, {1, -1, 3}, {1, 1, 3}, {-1, 1, 3}));  // 2 m wide at 3 m
  core::CameraCalibration calib;
  calib.intrinsics = Vga();
  PixelRayTable table(calib.intrinsics);
  io::ColorLinearizer lin(calib);
  cv::Mat color(480, 640, CV_8UC3), depth(480, 640, CV_16UC1, cv::Scalar(3 * 5000));
  cv::randu(color, 0, 256);
  SurfaceSamplerParams near_params;
  near_params.grazing_weight_deg = 30;  // weights on
  SurfaceSamplerParams roi_params;
  roi_params.roi = cv::Rect(100, 50, 300, 200);
  roi_params.pixel_stride = 2;
  Eigen::Isometry3d close = Eigen::Isometry3d::Identity(), aside = close;
  close.translation() = Eigen::Vector3d(0, 0, 2.5);  // the quad fills the image
  aside.translation() = Eigen::Vector3d(0.6, 0.2, 0);
  aside.linear() = Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitY()).toRotationMatrix();
  core::SurfaceSampleSet reused;
  SampleSurface(*scene, table, lin, close, color, cv::Mat(), 5000, near_params, &reused);
  ASSERT_EQ(reused.counts.no_hit, 0u);
  ASSERT_FALSE(reused.weight.empty());
  reused.exposure_fixed = true;  // as FrameSampler may leave it
  const size_t capacity = reused.position_world.capacity();
  SampleSurface(*scene, table, lin, aside, color, depth, 5000, roi_params, &reused);
  const core::SurfaceSampleSet fresh =
      SampleSurface(*scene, table, lin, aside, color, depth, 5000, roi_params);
  EXPECT_EQ(reused.position_world.capacity(), capacity) << "its storage was not kept";
  ASSERT_EQ(fresh.size(), 150u * 100u);
  EXPECT_GT(fresh.counts.no_hit, 1000u);
  EXPECT_GT(fresh.counts.used, 1000u);
  EXPECT_EQ(reused.image_width, fresh.image_width);
  EXPECT_EQ(reused.image_height, fresh.image_height);
  EXPECT_EQ(reused.focal_px, fresh.focal_px);
  EXPECT_EQ(reused.camera_centre_world, fresh.camera_centre_world);
  EXPECT_EQ(reused.saturation_linear, fresh.saturation_linear);
  EXPECT_EQ(reused.exposure_fixed, fresh.exposure_fixed);
  EXPECT_TRUE(SameBits(reused.pixel_index, fresh.pixel_index));
  EXPECT_TRUE(SameBits(reused.flags, fresh.flags));
  EXPECT_TRUE(SameBits(reused.weight, fresh.weight));
  EXPECT_TRUE(SameBits(reused.position_world, fresh.position_world));
  EXPECT_TRUE(SameBits(reused.normal_world, fresh.normal_world));
  EXPECT_TRUE(SameBits(reused.radiance_linear, fresh.radiance_linear));
  EXPECT_EQ(reused.counts.used, fresh.counts.used);
  EXPECT_EQ(reused.counts.no_hit, fresh.counts.no_hit);
  EXPECT_EQ(reused.counts.pixels, fresh.counts.pixels);
  for (size_t i = 0; i < fresh.size(); ++i) {
    if (!(fresh.flags[i] & core::kSampleRejectNoHit)) continue;
    ASSERT_TRUE(fresh.position_world[i].array().isNaN().all()) << i;
    ASSERT_TRUE(fresh.normal_world[i].array().isNaN().all()) << i;
    ASSERT_TRUE(fresh.radiance_linear[i].array().isNaN().all()) << i;
  }
}

TEST(SurfaceSampler, OccluderMissingFromTheMeshIsRejectedByDepth) {
  // The mesh has only a wall at 3 m; the depth also sees a box at 1.5 m in the image centre.
  const core::TriangleMesh wall = WallAt3m();
  auto scene = Scene(wall);
  core::CameraCalibration calib;
  calib.intrinsics = Vga();
  PixelRayTable table(calib.intrinsics);
  io::ColorLinearizer lin(calib);
  cv::Mat depth(480, 640, CV_16UC1, cv::Scalar(3 * 5000));
  const cv::Rect occluder(270, 190, 100, 100);
  depth(occluder).setTo(static_cast<int>(1.5 * 5000));
  cv::Mat color(480, 640, CV_8UC3, cv::Scalar(60, 70, 80));
  color.at<cv::Vec3b>(5, 5) = {255, 10, 10};
  SurfaceSamplerParams params;
  params.depth_edge_px = 2;
  params.saturation_edge_px = 0;  // the one saturated pixel is counted, not taken for a blur
  core::SurfaceSampleSet s =
      SampleSurface(*scene, table, lin, Eigen::Isometry3d::Identity(), color, depth, 5000, params);
  EXPECT_EQ(s.counts.pixels, 640u * 480u);
  EXPECT_EQ(s.counts.depth_mismatch, 100u * 100u);
  // The wall within depth_edge_px (2) of the occluder's outline is a depth edge.
  const cv::Rect band(268, 188, 104, 104);
  EXPECT_EQ(s.counts.depth_edge, 104u * 104u - 100u * 100u);
  EXPECT_EQ(s.counts.used, 640u * 480u - 104u * 104u);
  EXPECT_EQ(s.counts.saturated, 1u);
  for (size_t i = 0; i < s.size(); ++i) {
    const int u = s.pixel_index[i] % 640, v = s.pixel_index[i] / 640;
    const bool inside = occluder.contains(cv::Point(u, v));
    EXPECT_EQ((s.flags[i] & core::kSampleRejectDepthMismatch) != 0, inside) << u << "," << v;
    const bool edge = band.contains(cv::Point(u, v)) && !inside;
    EXPECT_EQ((s.flags[i] & core::kSampleRejectDepthEdge) != 0, edge) << u << "," << v;
  }
  const size_t centre = 240 * 640 + 100;
  EXPECT_NEAR(s.radiance_linear[centre].x(), lin.Linear(80), 1e-7) << "RGB from BGR";
  EXPECT_LT(s.normal_world[centre].dot(Eigen::Vector3f(0, 0, 1)), -0.999f)
      << "normal faces the camera";
}

// A wall at 45 degrees to the optical axis: past grazing_weight_deg each sample's weight is the
// cosine of its own view angle (from the camera centre to its point) over the cosine of the
// limit, and 1 before it; off (90), no weights at all.
TEST(SurfaceSampler, GrazingWeightIsTheProjectedAreaPastItsAngle) {
  const core::TriangleMesh ramp = Ramp45();
  auto scene = Scene(ramp);
  core::CameraCalibration calib;
  calib.intrinsics = Vga();
  PixelRayTable table(calib.intrinsics);
  io::ColorLinearizer lin(calib);
  const cv::Mat color(480, 640, CV_8UC3, cv::Scalar(60, 70, 80));
  SurfaceSamplerParams p;
  p.check_depth = false;
  core::SurfaceSampleSet s =
      SampleSurface(*scene, table, lin, Eigen::Isometry3d::Identity(), color, cv::Mat(), 5000, p);
  EXPECT_TRUE(s.weight.empty()) << "off by default";
  p.grazing_weight_deg = 50;
  s = SampleSurface(*scene, table, lin, Eigen::Isometry3d::Identity(), color, cv::Mat(), 5000, p);
  ASSERT_EQ(s.weight.size(), s.size());
  const Eigen::Vector3d normal = Eigen::Vector3d(-1, 0, 1).normalized();
  const double cos_limit = std::cos(50 * M_PI / 180);
  size_t below = 0, full = 0;
  for (size_t i = 0; i < s.size(); ++i) {
    if (s.flags[i] & core::kSampleRejectMask) continue;
    const Eigen::Vector3d x = s.position_world[i].cast<double>();
    const double cos_view = std::abs(normal.dot(x.normalized()));
    const double want = cos_view < cos_limit ? cos_view / cos_limit : 1.0;
    EXPECT_NEAR(s.weight[i], want, 1e-5) << i;
    below += want < 1, full += want == 1;
  }
  EXPECT_GT(below, 10000u);
  EXPECT_GT(full, 10000u);
}

// A camera that reports each frame's exposure (a V4L2 webcam under auto exposure): the same wall
// seen at twice the exposure reads the same radiance, to the code's rounding, once scaled to
// the first reported exposure; without a report it reads twice as bright.
TEST(FrameSampler, AReportedExposureScalesRadianceToTheFirstReported) {
  const core::TriangleMesh wall = WallAt3m();
  core::CameraCalibration calib;
  calib.intrinsics = Vga();
  const io::ColorLinearizer lin(calib);
  const cv::Mat depth(480, 640, CV_16UC1, cv::Scalar(3 * 5000));
  const uint8_t code = 90;
  const uint8_t code_at_twice = lin.Code(2 * lin.Linear(code));
  ASSERT_GT(code_at_twice, code);
  const cv::Mat once(480, 640, CV_8UC3, cv::Scalar::all(code));
  const cv::Mat twice(480, 640, CV_8UC3, cv::Scalar::all(code_at_twice));
  FrameSampler sampler(Scene(wall), {});
  const size_t centre = 240 * 640 + 320;
  double relative = 0;  // the last frame's exposure over the reference, as the set says
  auto radiance = [&](const cv::Mat& color, double exposure_s, float* saturation = nullptr) {
    const core::SurfaceSampleSet s =
        sampler.Sample(color, depth, calib, Eigen::Isometry3d::Identity(), exposure_s);
    if (saturation) *saturation = s.saturation_linear;
    relative = s.exposure_relative;
    return static_cast<double>(s.radiance_linear[centre].y());
  };
  const double L = lin.Linear(code);
  float sat_once = 0, sat_twice = 0;
  EXPECT_DOUBLE_EQ(radiance(once, 0.0), L) << "no report: as the calibration says";
  EXPECT_EQ(sampler.reference_exposure_s(), 0.0);
  EXPECT_DOUBLE_EQ(radiance(once, 0.01, &sat_once), L) << "the first report is the reference";
  EXPECT_EQ(sampler.reference_exposure_s(), 0.01);
  EXPECT_NEAR(radiance(twice, 0.02, &sat_twice), L, 0.02 * L);
  EXPECT_DOUBLE_EQ(relative, 2.0) << "what a scorer multiplies the field by for this frame";
  EXPECT_FLOAT_EQ(sat_twice, 0.5f * sat_once) << "a code of 255 means half as much light";
  EXPECT_NEAR(radiance(twice, 0.0), 2 * L, 0.04 * L) << "unreported: not scaled";
  EXPECT_DOUBLE_EQ(relative, 1.0);
  for (double bad : {-0.01, std::nan(""), double{INFINITY}}) {
    try {
      radiance(once, bad);
      FAIL() << bad;
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find("exposure_s"), std::string::npos) << e.what();
    }
  }
}

// Colour and depth of a real sensor are registered to a pixel or two at best, so next to a depth
// step a pixel's colour may come from the other surface. A step in the mesh, matched by the
// depth: exactly the columns within depth_edge_px of it are rejected, and a slanted plane, whose
// depth changes smoothly, is not.
TEST(SurfaceSampler, DepthEdgeRejectsTheBandBesideAStepAndNotARamp) {
  core::TriangleMesh step;  // x < 0 at 3 m, x >= 0 at 2 m
  step.vertices = {{-20, -20, 3}, {0, -20, 3},  {0, 20, 3},  {-20, 20, 3},
                   {0, -20, 2},   {20, -20, 2}, {20, 20, 2}, {0, 20, 2}};
  step.triangles = {{0, 1, 2}, {0, 2, 3}, {4, 5, 6}, {4, 6, 7}};
  core::CameraCalibration calib;
  calib.intrinsics = Vga();
  calib.intrinsics.cx = 319.75;  // the step (x = 0) falls between columns 319 and 320
  PixelRayTable table(calib.intrinsics);
  io::ColorLinearizer lin(calib);
  cv::Mat depth(480, 640, CV_16UC1, cv::Scalar(3 * 5000));
  depth.colRange(320, 640).setTo(2 * 5000);
  const cv::Mat color(480, 640, CV_8UC3, cv::Scalar(60, 70, 80));
  auto scene = Scene(step);
  SurfaceSamplerParams p;
  p.depth_edge_px = 2;
  core::SurfaceSampleSet s =
      SampleSurface(*scene, table, lin, Eigen::Isometry3d::Identity(), color, depth, 5000, p);
  EXPECT_EQ(s.counts.depth_mismatch, 0u);
  EXPECT_EQ(s.counts.depth_edge, 4u * 480u) << "columns 318 to 321";
  for (size_t i = 0; i < s.size(); ++i) {
    const int u = s.pixel_index[i] % 640;
    EXPECT_EQ((s.flags[i] & core::kSampleRejectDepthEdge) != 0, u >= 318 && u <= 321) << u;
  }
  p.depth_edge_px = 0;
  s = SampleSurface(*scene, table, lin, Eigen::Isometry3d::Identity(), color, depth, 5000, p);
  EXPECT_EQ(s.counts.depth_edge, 0u) << "off";
  EXPECT_EQ(s.counts.used, 640u * 480u);

  // A wall at 45 degrees, 2 m away in the centre: its depth grows by about 2/500 of itself per
  // pixel, a fifth of the limit over the window.
  const core::TriangleMesh ramp = Ramp45();
  auto ramp_scene = Scene(ramp);
  p.depth_edge_px = 2;
  p.check_depth = false;  // depth from the cast below, exactly
  s = SampleSurface(*ramp_scene, table, lin, Eigen::Isometry3d::Identity(), color, cv::Mat(), 5000,
                    p);
  cv::Mat ramp_depth(480, 640, CV_16UC1, cv::Scalar(0));
  for (size_t i = 0; i < s.size(); ++i) {
    if (s.flags[i] & core::kSampleRejectMask) continue;
    ramp_depth.at<uint16_t>(s.pixel_index[i] / 640, s.pixel_index[i] % 640) =
        static_cast<uint16_t>(std::lround(s.position_world[i].z() * 5000));
  }
  p.check_depth = true;
  s = SampleSurface(*ramp_scene, table, lin, Eigen::Isometry3d::Identity(), color, ramp_depth, 5000,
                    p);
  EXPECT_EQ(s.counts.depth_edge, 0u);
  EXPECT_GT(s.counts.used, 640u * 400u);
}

// A source far brighter than the clip level saturates every pixel its blur touches, so the
// saturated band round it lies on the dark surround. Exactly the saturated pixels within
// saturation_edge_px of a pixel darker than saturation_edge_dark of the top code are rejected
// (counted by brute force over each pixel's neighbourhood); a bright texture that saturates in
// places, with no dark pixel near, keeps every sample.
TEST(SurfaceSampler, SaturationEdgeRejectsASourcesBlurredRimAndNotABrightTexture) {
  auto scene = Scene(WallAt3m());
  core::CameraCalibration calib;
  calib.intrinsics = Vga();
  PixelRayTable table(calib.intrinsics);
  io::ColorLinearizer lin(calib);
  cv::Mat color(480, 640, CV_8UC3, cv::Scalar(40, 50, 60));            // dark: ~4 % of the top code
  color(cv::Rect(200, 200, 60, 60)).setTo(cv::Scalar(255, 255, 255));  // the source
  color.at<cv::Vec3b>(100, 100) = {10, 10, 255};                       // one channel saturated
  // A lit brick wall: bricks at the top code, mortar at code 200 (~58 %), 8 px of it round them.
  const cv::Rect wall(400, 100, 80, 80);
  color(wall).setTo(cv::Scalar(200, 200, 200));
  for (int v = wall.y + 8; v < wall.y + wall.height - 8; ++v) {
    for (int u = wall.x + 8; u < wall.x + wall.width - 8; ++u) {
      if (((u / 6) + (v / 3)) % 2 == 0) color.at<cv::Vec3b>(v, u) = {255, 255, 255};
    }
  }
  SurfaceSamplerParams p;
  p.check_depth = false;
  ASSERT_EQ(p.saturation_edge_px, 2);
  ASSERT_EQ(p.saturation_edge_dark, 0.15);
  core::SurfaceSampleSet s =
      SampleSurface(*scene, table, lin, Eigen::Isometry3d::Identity(), color, cv::Mat(), 5000, p);
  auto brightest = [&](int u, int v) {
    const cv::Vec3b c = color.at<cv::Vec3b>(v, u);
    return std::max({c[0], c[1], c[2]});
  };
  uint32_t expected_count = 0, saturated_kept = 0;
  for (size_t i = 0; i < s.size(); ++i) {
    const int u = s.pixel_index[i] % 640, v = s.pixel_index[i] / 640;
    bool expected = false;
    if (brightest(u, v) == 255) {
      for (int dv = -2; dv <= 2; ++dv) {
        for (int du = -2; du <= 2; ++du) {
          const int uu = u + du, vv = v + dv;
          if (uu < 0 || vv < 0 || uu >= 640 || vv >= 480) continue;
          expected |= lin.Linear(brightest(uu, vv)) < 0.15 * lin.Linear(255);
        }
      }
      if (!expected) ++saturated_kept;
    }
    expected_count += expected;
    ASSERT_EQ((s.flags[i] & core::kSampleRejectSaturationEdge) != 0, expected) << u << "," << v;
    if (expected) {
      EXPECT_NE(s.flags[i] & core::kSampleRejectMask, 0) << "not learned from";
    }
  }
  EXPECT_EQ(expected_count, 60u * 60u - 56u * 56u + 1u) << "the source's rim and the lone pixel";
  EXPECT_EQ(s.counts.saturation_edge, expected_count);
  EXPECT_EQ(s.counts.saturated, saturated_kept);
  EXPECT_EQ(s.counts.used, 640u * 480u - expected_count);
  for (int v = wall.y; v < wall.y + wall.height; ++v) {
    for (int u = wall.x; u < wall.x + wall.width; ++u) {
      ASSERT_EQ(s.flags[v * 640 + u] & core::kSampleRejectSaturationEdge, 0) << "brick " << u;
    }
  }
  p.saturation_edge_px = 0;
  s = SampleSurface(*scene, table, lin, Eigen::Isometry3d::Identity(), color, cv::Mat(), 5000, p);
  EXPECT_EQ(s.counts.saturation_edge, 0u) << "off";
  EXPECT_EQ(s.counts.used, 640u * 480u);
  p.saturation_edge_dark = 1.5;
  EXPECT_THROW(
      SampleSurface(*scene, table, lin, Eigen::Isometry3d::Identity(), color, cv::Mat(), 5000, p),
      std::invalid_argument);
}

// The behaviour the rejection is for, against the wall's true radiance. A 40 cm square lamp on
// a dark wall 3 m away, seen from nine positions; every pixel whose footprint reaches within
// 1.5 px of the lamp saturates, as a lens and a pixel filter make it. Learned through the
// ray-caster's sampler and the learner, the wall 2 to 4.5 cm beside the lamp reads the lamp's
// blur without the rejection (too bright, then too dark where the models' slopes overshoot), and
// the wall with it. Nearer, within one support radius of the lamp's own models (2 cm), Eq. 4
// blends them in either way.
TEST(SaturationEdge, KeepsALampsBlurOffTheWallBesideIt) {
  auto scene = Scene(WallAt3m());
  core::CameraCalibration calib;
  calib.intrinsics = Vga();
  PixelRayTable table(calib.intrinsics);
  io::ColorLinearizer lin(calib);
  const double half_m = 0.2, blur_m = 1.5 * 3.0 / calib.intrinsics.fx;
  int wall_code = 0;
  while (lin.Linear(static_cast<uint8_t>(wall_code)) < 0.05) ++wall_code;
  const double wall_L = lin.Linear(static_cast<uint8_t>(wall_code));
  auto learn = [&](int saturation_edge_px) {
    SurfaceSamplerParams p;
    p.saturation_edge_px = saturation_edge_px;
    illum::IlluminationLearner learner;
    for (int k = 0; k < 9; ++k) {
      const Eigen::Vector3d t(0.1 * (k % 3 - 1), 0.1 * (k / 3 - 1), 0);
      cv::Mat color(480, 640, CV_8UC3);
      for (int v = 0; v < 480; ++v) {
        for (int u = 0; u < 640; ++u) {
          const Eigen::Vector2d x(t.x() + 3.0 * (u - calib.intrinsics.cx) / calib.intrinsics.fx,
                                  t.y() + 3.0 * (v - calib.intrinsics.cy) / calib.intrinsics.fy);
          const bool lit = x.cwiseAbs().maxCoeff() <= half_m + blur_m;
          color.at<cv::Vec3b>(v, u) = cv::Vec3b::all(static_cast<uint8_t>(lit ? 255 : wall_code));
        }
      }
      const core::SurfaceSampleSet s =
          SampleSurface(*scene, table, lin, Eigen::Isometry3d(Eigen::Translation3d(t)), color,
                        cv::Mat(), 5000, p);
      learner.LearnFrame(illum::BatchView(s));
    }
    const auto field = learner.Snapshot();
    double err = 0;
    int n = 0;
    for (double d = 0.02; d <= 0.0451; d += 0.005) {
      for (double y = -0.15; y <= 0.151; y += 0.05) {
        for (const Eigen::Vector2f& at :
             {Eigen::Vector2f(half_m + d, y), Eigen::Vector2f(y, -half_m - d)}) {
          Eigen::Vector3f L;
          EXPECT_TRUE(field->Query({at.x(), at.y(), 3.0f}, {0, 0, -1}, &L)) << at.transpose();
          err += std::abs(L.mean() - wall_L) / wall_L;
          ++n;
        }
      }
    }
    return err / n;
  };
  const double with = learn(2), without = learn(0);
  std::printf("relative error of the wall 2 to 4.5 cm beside the lamp: %.3f with, %.3f without\n",
              with, without);
  EXPECT_LT(with, 0.1);
  EXPECT_GT(without, 0.5) << "the blur is what the rejection keeps out";
}

TEST(SurfaceSampler, GrazingNoHitStrideAndRoi) {
  core::TriangleMesh floor;
  // y = 1, below the camera, reaching far enough that every ray below the horizon hits it.
  floor.vertices = {{-1e5f, 1, 0}, {1e5f, 1, 0}, {1e5f, 1, 1e5f}, {-1e5f, 1, 1e5f}};
  floor.triangles = {{0, 1, 2}, {0, 2, 3}};
  auto scene = Scene(floor);
  core::CameraCalibration calib;
  calib.intrinsics = Vga();
  PixelRayTable table(calib.intrinsics);
  io::ColorLinearizer lin(calib);
  cv::Mat color(480, 640, CV_8UC3, cv::Scalar(1, 2, 3));
  SurfaceSamplerParams p;
  p.pixel_stride = 4;
  p.roi = cv::Rect(0, 0, 640, 480);
  p.grazing_limit_deg = 85;
  core::SurfaceSampleSet s =
      SampleSurface(*scene, table, lin, Eigen::Isometry3d::Identity(), color, cv::Mat(), 5000, p);
  EXPECT_EQ(s.counts.pixels, 160u * 120u);
  // Upper half looks above the horizon: no hit. Rows just below it graze the floor.
  EXPECT_EQ(s.counts.no_hit, 160u * 60u);
  EXPECT_GT(s.counts.grazing, 0u);
  for (size_t i = 0; i < s.size(); ++i) {
    if (s.flags[i] & core::kSampleRejectGrazing) {
      const Eigen::Vector3f d = table.Direction(s.pixel_index[i]).normalized();
      EXPECT_GT(std::acos(std::abs(d.y())) * 180 / M_PI, 85.0 - 1e-3);
    }
  }
  p.roi = cv::Rect(600, 440, 100, 100);  // clipped to the image
  p.pixel_stride = 1;
  s = SampleSurface(*scene, table, lin, Eigen::Isometry3d::Identity(), color, cv::Mat(), 5000, p);
  EXPECT_EQ(s.counts.pixels, 40u * 40u);
  EXPECT_THROW(SampleSurface(*scene, table, lin, Eigen::Isometry3d(Eigen::Matrix4d::Constant(NAN)),
                             color, cv::Mat(), 5000, p),
               std::invalid_argument);
}

fs::path Write(const std::string& name, const std::string& text, bool binary = false) {
  fs::path dir = fs::temp_directory_path() / "relume_mesh_test";
  fs::create_directories(dir);
  std::ofstream out(dir / name, binary ? std::ios::binary : std::ios::out);
  out << text;
  return dir / name;
}

TEST(MeshIo, PlyAsciiBinaryAndObjLoadTheSameTriangles) {
  const std::string header =
      "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\n"
      "property float z\nelement face 3\nproperty list uchar int vertex_indices\nend_header\n";
  // The third face repeats a vertex: degenerate.
  fs::path ascii =
      Write("a.ply", header + "0 0 0\n1 0 0\n1 1 0\n0 1 0\n3 0 1 2\n3 0 2 3\n3 0 0 1\n");
  MeshLoadReport report;
  core::TriangleMesh a = LoadMesh(ascii.string(), &report);
  EXPECT_EQ(report.degenerate_dropped, 1u);
  ASSERT_EQ(a.triangles.size(), 2u);
  EXPECT_EQ(a.vertices.size(), 4u);

  std::string bin =
      "ply\nformat binary_little_endian 1.0\nelement vertex 4\nproperty float x\n"
      "property float y\nproperty float z\nelement face 2\nproperty list uchar int "
      "vertex_indices\nend_header\n";
  const float v[12] = {0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0};
  bin.append(reinterpret_cast<const char*>(v), sizeof v);
  for (int f : {0, 1}) {
    const unsigned char n = 3;
    const int idx[3] = {0, f == 0 ? 1 : 2, f == 0 ? 2 : 3};
    bin.append(reinterpret_cast<const char*>(&n), 1);
    bin.append(reinterpret_cast<const char*>(idx), sizeof idx);
  }
  core::TriangleMesh b = LoadMesh(Write("b.ply", bin, true).string());
  ASSERT_EQ(b.triangles.size(), 2u);
  core::TriangleMesh o =
      LoadMesh(Write("c.obj", "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n").string());
  ASSERT_EQ(o.triangles.size(), 2u) << "a quad is triangulated";
  for (const core::TriangleMesh* m : {&b, &o}) {
    double area = 0;
    for (const auto& t : m->triangles) {
      area += 0.5 * (m->vertices[t[1]] - m->vertices[t[0]])
                        .cross(m->vertices[t[2]] - m->vertices[t[0]])
                        .norm();
    }
    EXPECT_NEAR(area, 1.0, 1e-6);
  }
}

TEST(MeshIo, ErrorsNameTheFile) {
  try {
    LoadMesh("/no/such/mesh.ply");
    FAIL();
  } catch (const MeshError& e) {
    EXPECT_NE(std::string(e.what()).find("/no/such/mesh.ply"), std::string::npos);
  }
  fs::path all_bad =
      Write("bad.ply",
            "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
            "property float z\nelement face 1\nproperty list uchar int vertex_indices\n"
            "end_header\n0 0 0\n1 1 1\n2 2 2\n3 0 1 2\n");
  try {
    LoadMesh(all_bad.string());
    FAIL();
  } catch (const MeshError& e) {
    EXPECT_NE(std::string(e.what()).find("no valid triangle"), std::string::npos) << e.what();
  }
  EXPECT_THROW(LoadMesh(Write("garbage.ply", "ply\nthis is not a ply file\n").string()), MeshError);
}

std::string MeshError_(const fs::path& path) {
  try {
    LoadMesh(path.string());
  } catch (const MeshError& e) {
    EXPECT_NE(std::string(e.what()).find(path.string()), std::string::npos) << e.what();
    return e.what();
  }
  return "(accepted)";
}

// Malformed PLY files are refused by relume's header check before Assimp reads them (Debian's
// Assimp read out of bounds on the first, found by fuzz/run.sh).
TEST(MeshIo, MalformedTruncatedAndOutOfRangePlyFilesAreNamed) {
  const std::string bin_header =
      "ply\nformat binary_little_endian 1.0\nelement vertex 4\nproperty float x\n"
      "property float y\nproperty float z\nelement face 2\nproperty list uchar int "
      "vertex_indices\nend_header\n";
  std::string body;
  const float v[12] = {0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0};
  body.append(reinterpret_cast<const char*>(v), sizeof v);
  for (int f : {0, 1}) {
    const unsigned char n = 3;
    const int idx[3] = {0, f == 0 ? 1 : 2, f == 0 ? 2 : 3};
    body.append(reinterpret_cast<const char*>(&n), 1);
    body.append(reinterpret_cast<const char*>(idx), sizeof idx);
  }
  ASSERT_EQ(MeshError_(Write("ok.ply", bin_header + body, true)), "(accepted)");
  // No end_header (the fuzzer's crash): the header runs into the binary body.
  std::string no_end = bin_header;
  no_end.replace(no_end.find("end_header"), 10, "commentder");
  EXPECT_NE(MeshError_(Write("no_end.ply", no_end + body, true)).find("PLY header"),
            std::string::npos);
  // Truncated: the vertices alone need 48 bytes.
  EXPECT_NE(MeshError_(Write("cut.ply", bin_header + body.substr(0, 30), true)).find("truncated"),
            std::string::npos);
  // A count far beyond the file.
  std::string huge = bin_header;
  huge.replace(huge.find("vertex 4"), 8, "vertex 4000000000");
  EXPECT_NE(MeshError_(Write("huge.ply", huge + body, true)).find("declares 4000000000"),
            std::string::npos);
  EXPECT_NE(MeshError_(Write("type.ply",
                             "ply\nformat ascii 1.0\nelement vertex 1\n"
                             "property quad x\nend_header\n0\n"))
                .find(":4: unknown property type 'quad'"),
            std::string::npos);
  EXPECT_NE(MeshError_(Write("fmt.ply", "ply\nformat binary_middle_endian 1.0\nend_header\n"))
                .find("unknown PLY format"),
            std::string::npos);
  // A list count past the body's end: Assimp would size the list from it before reading.
  std::string long_list = body;
  long_list[48] = static_cast<char>(200);
  EXPECT_NE(MeshError_(Write("list.ply", bin_header + long_list, true))
                .find("face' item 0: list count 200 runs past the file's end"),
            std::string::npos);
  std::string signed_count = bin_header;
  signed_count.replace(signed_count.find("list uchar"), 10, "list char");
  EXPECT_NE(MeshError_(Write("neg.ply", signed_count + long_list, true)).find("is negative"),
            std::string::npos);
  std::string float_count = bin_header;
  float_count.replace(float_count.find("list uchar"), 10, "list float");
  EXPECT_NE(MeshError_(Write("fcount.ply", float_count + body, true))
                .find(":8: list count type 'float' is not an integer type"),
            std::string::npos);
  // ASCII: a count beyond its line's values (the fuzzer's 2.4 GB allocation), beyond the count
  // type's range, a value that is not a number, and a line with values left over.
  const std::string ascii_header =
      "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
      "property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n";
  const std::string verts = "0 0 0\n1 0 0\n1 1 0\n";
  ASSERT_EQ(MeshError_(Write("a_ok.ply", ascii_header + verts + "3 0 1 2\n")), "(accepted)");
  EXPECT_NE(MeshError_(Write("a_list.ply", ascii_header + verts + "5999999 0 1 2\n"))
                .find(":13: element 'face' list count '5999999' is not a whole number"),
            std::string::npos);
  EXPECT_NE(MeshError_(Write("a_range.ply", ascii_header + verts + "300 0 1 2\n"))
                .find("list count '300'"),
            std::string::npos);
  EXPECT_NE(MeshError_(Write("a_nan.ply", ascii_header + "0 0 0\n1 0 0\n1 1 2.\xff\n3 0 1 2\n"))
                .find(":12: element 'vertex' value '2.\xff' is not a number"),
            std::string::npos);
  EXPECT_NE(MeshError_(Write("a_extra.ply", ascii_header + "0 0 0 0\n1 0 0\n1 1 0\n3 0 1 2\n"))
                .find(":10: element 'vertex' has 4 values, its properties take 3"),
            std::string::npos);
  EXPECT_NE(MeshError_(Write("a_short.ply", ascii_header + verts)).find("truncated"),
            std::string::npos);
  // Indices past the vertices: those faces are dropped, the rest load.
  const std::string ascii =
      "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\n"
      "property float z\nelement face 3\nproperty list uchar int vertex_indices\nend_header\n"
      "0 0 0\n1 0 0\n1 1 0\n0 1 0\n3 0 1 2\n3 0 2 99\n3 0 2 -5\n";
  MeshLoadReport report;
  const core::TriangleMesh m = LoadMesh(Write("index.ply", ascii).string(), &report);
  EXPECT_EQ(m.triangles.size(), 1u);
  for (const auto& t : m.triangles) EXPECT_LT(t.maxCoeff(), 4);
}

TEST(MeshIo, RoomAMeshLoads) {
  const fs::path mesh = fs::path(RELUME_SHARED_DATA_DIR) / "room_a" / "mesh" / "scene.ply";
  if (!fs::exists(mesh)) GTEST_SKIP() << "shared data not found at " << mesh;
  core::TriangleMesh m = LoadMesh(mesh.string());
  EXPECT_GT(m.triangles.size(), 10u);
}

TEST(Embree, ErrorsSurfaceAsExceptions) {
  auto device = std::make_shared<const EmbreeDevice>();
  EmbreeScene scene(device);
  core::TriangleMesh bad;
  bad.vertices = {{0, 0, 0}, {1, 0, NAN}, {0, 1, 0}};
  bad.triangles = {{0, 1, 2}};
  EXPECT_THROW(scene.AddMesh(bad), EmbreeError);
  EXPECT_THROW(scene.Intersect(nullptr, nullptr, 0), EmbreeError) << "query before commit";
}

}  // namespace
}  // namespace relume::geometry
