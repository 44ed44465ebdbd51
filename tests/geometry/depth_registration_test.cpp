// Depth registration against the colour camera's own render of the same room.

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <stdexcept>
#include <vector>

#include <opencv2/calib3d.hpp>

#include "lib/geometry/depth_registration.h"
#include "lib/geometry/frame_sampler.h"
#include "lib/geometry/mesh_io.h"
#include "tests/geometry/scenes.h"

namespace relume::geometry {
namespace {

core::CameraCalibration ColorCamera(double f) {
  core::CameraCalibration c;
  c.source = "test.yaml";
  c.intrinsics = {160, 120, f, f, 79.5, 59.5, {}};
  c.depth_scale = 5000;
  return c;
}

Eigen::Isometry3d Offset(double x_m, double yaw_deg, double roll_deg) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translate(Eigen::Vector3d(x_m, 0.004, -0.002));
  T.rotate(Eigen::AngleAxisd(yaw_deg * M_PI / 180, Eigen::Vector3d::UnitY()));
  T.rotate(Eigen::AngleAxisd(roll_deg * M_PI / 180, Eigen::Vector3d::UnitZ()));
  return T;
}

struct Comparison {
  double covered = 0;      // share of the colour pixels away from depth edges with a reading
  double max_rel_err = 0;  // largest |registered - truth| / truth there
  int near_edge = 0, far_where_near = 0;
};

// registered against the colour camera's truth, over the pixels more than 2 px from a depth edge
// of the truth (where a footprint may spill a pixel over) and seen by the depth camera (its
// truth, registered by ray-casting its points would be needed to know which; the check takes
// pixels whose truth is within the depth camera's view by projecting them).
Comparison Compare(const cv::Mat& registered, const cv::Mat& truth, const cv::Mat& seen) {
  Comparison r;
  int n = 0, hit = 0;
  for (int v = 2; v < truth.rows - 2; ++v) {
    for (int u = 2; u < truth.cols - 2; ++u) {
      const double z = truth.at<uint16_t>(v, u);
      if (z == 0 || !seen.at<uint8_t>(v, u)) continue;
      bool edge = false;
      for (int dv = -2; dv <= 2; ++dv) {
        for (int du = -2; du <= 2; ++du) {
          const double zn = truth.at<uint16_t>(v + dv, u + du);
          edge |= zn == 0 || std::abs(zn - z) > 0.02 * z;
        }
      }
      if (edge) {
        ++r.near_edge;
        continue;
      }
      ++n;
      const double got = registered.at<uint16_t>(v, u);
      if (got == 0) continue;
      ++hit;
      r.max_rel_err = std::max(r.max_rel_err, std::abs(got - z) / z);
      if (got > 1.05 * z) ++r.far_where_near;
    }
  }
  r.covered = n > 0 ? static_cast<double>(hit) / n : 0;
  return r;
}

// Colour pixels whose surface point the depth camera sees: its ray from the depth camera hits
// the same point.
cv::Mat SeenByDepth(const EmbreeScene& scene, const cv::Mat& truth,
                    const core::CameraCalibration& c, const Eigen::Isometry3d& world_from_color) {
  const PixelRayTable color_rays(c.intrinsics);
  const Eigen::Isometry3d world_from_depth = world_from_color * c.depth_camera->color_from_depth;
  cv::Mat seen(truth.size(), CV_8U, cv::Scalar(0));
  std::vector<Ray> ray(1);
  std::vector<Hit> hit(1);
  for (int v = 0; v < truth.rows; ++v) {
    for (int u = 0; u < truth.cols; ++u) {
      const double z = truth.at<uint16_t>(v, u) / c.depth_scale;
      if (!(z > 0)) continue;
      const Eigen::Vector3d p_world =
          world_from_color * (z * color_rays.Direction(u, v).cast<double>());
      const Eigen::Vector3d p_depth = world_from_depth.inverse() * p_world;
      if (!(p_depth.z() > 0)) continue;
      const Eigen::Vector2d px = ProjectToPixel(c.depth_camera->intrinsics, p_depth);
      if (px.x() < 0 || px.y() < 0 || px.x() > c.intrinsics.width - 1 ||
          px.y() > c.intrinsics.height - 1) {
        continue;
      }
      const Eigen::Vector3d o = world_from_depth.translation();
      const Eigen::Vector3d d = (p_world - o).normalized();
      ray[0] = Ray{o.cast<float>(), d.cast<float>(), 0.0f, 1e30f};
      scene.IntersectHere(ray.data(), hit.data(), 1);
      if (hit[0].valid() && std::abs(hit[0].t - (p_world - o).norm()) < 2e-3) {
        seen.at<uint8_t>(v, u) = 1;
      }
    }
  }
  return seen;
}

struct Case {
  const char* name;
  double color_f, depth_f;
  Eigen::Isometry3d color_from_depth;
  std::vector<double> color_distortion, depth_distortion;
};

TEST(DepthRegistration, MatchesTheColourCamerasOwnDepthOfTheRoom) {
  const auto room = MakeMeshScene(test::FurnishedRoom());
  const EmbreeScene& scene = *room;
  const Eigen::Isometry3d world_from_color =
      test::LookFrom(Eigen::Vector3d(0.6, 0.8, 1.3), 0.5, -0.25);
  const std::vector<Case> cases = {
      {"same intrinsics, 25 mm and 1 degree", 140, 140, Offset(0.025, 1, 0), {}, {}},
      {"a coarser colour camera", 120, 150, Offset(-0.025, -2, 0), {}, {}},
      {"a finer colour camera (2x)", 200, 100, Offset(0.025, 1, 0), {}, {}},
      {"rolled 20 degrees, both distorted",
       140,
       130,
       Offset(0.03, 2, 20),
       {0.08, -0.05, 0.001, -0.001, 0.01},
       {-0.1, 0.02, 0, 0, 0}},
  };
  for (const Case& k : cases) {
    SCOPED_TRACE(k.name);
    core::CameraCalibration c = ColorCamera(k.color_f);
    c.intrinsics.distortion = k.color_distortion;
    core::DepthCamera depth;
    depth.intrinsics = {160, 120, k.depth_f, k.depth_f, 80.5, 58.5, k.depth_distortion};
    depth.color_from_depth = k.color_from_depth;
    c.depth_camera = depth;
    const cv::Mat depth_raw = test::RenderDepth(scene, PixelRayTable(depth.intrinsics),
                                                world_from_color * depth.color_from_depth);
    const cv::Mat truth = test::RenderDepth(scene, PixelRayTable(c.intrinsics), world_from_color);
    DepthRegistrar registrar;
    const cv::Mat registered = registrar.InColor(depth_raw, c).clone();
    const Comparison r = Compare(registered, truth, SeenByDepth(scene, truth, c, world_from_color));
    EXPECT_GT(r.covered, 0.995);
    EXPECT_LT(r.max_rel_err, 0.01);
    EXPECT_EQ(r.far_where_near, 0);
    // Unregistered, the same map is far from the truth: the check above can fail.
    const Comparison raw =
        Compare(depth_raw, truth, SeenByDepth(scene, truth, c, world_from_color));
    EXPECT_GT(raw.max_rel_err, 0.05);
  }
}

TEST(DepthRegistration, TheNearerSurfaceWinsWhereTwoMeetInTheColourImage) {
  // A 1 m wide board 1 m in front of a wall 3 m away, seen from a depth camera 10 cm to the
  // side: in the colour image the board hides wall the depth camera saw beside it.
  core::TriangleMesh mesh;
  test::AddBox(&mesh, Eigen::Vector3f(-0.5f, -0.5f, 1.0f), Eigen::Vector3f(0.5f, 0.5f, 1.01f));
  test::AddBox(&mesh, Eigen::Vector3f(-5, -5, 3.0f), Eigen::Vector3f(5, 5, 3.01f));
  const auto board = MakeMeshScene(mesh);
  const EmbreeScene& scene = *board;
  core::CameraCalibration c = ColorCamera(100);
  core::DepthCamera depth;
  depth.intrinsics = c.intrinsics;
  depth.color_from_depth = Eigen::Isometry3d(Eigen::Translation3d(0.1, 0, 0));
  c.depth_camera = depth;
  const Eigen::Isometry3d world_from_color = Eigen::Isometry3d::Identity();
  const cv::Mat depth_raw =
      test::RenderDepth(scene, PixelRayTable(depth.intrinsics), depth.color_from_depth);
  const cv::Mat truth = test::RenderDepth(scene, PixelRayTable(c.intrinsics), world_from_color);
  DepthRegistrar registrar;
  const cv::Mat& registered = registrar.InColor(depth_raw, c);
  const Comparison r = Compare(registered, truth, SeenByDepth(scene, truth, c, world_from_color));
  EXPECT_GT(r.covered, 0.995);
  EXPECT_EQ(r.far_where_near, 0);
  EXPECT_LT(r.max_rel_err, 0.01);
  // Left of the board (its edge at u = 29.5 in the colour image) lies wall that the board hides
  // from the depth camera: the depth camera's rays past the board's edge meet the wall at x =
  // -1.7 m, u = 22.8. Nothing was measured there, and nothing may be painted there.
  int wall_read_in_shadow = 0;
  for (int v = 40; v < 80; ++v) {
    for (int u = 24; u <= 28; ++u) wall_read_in_shadow += registered.at<uint16_t>(v, u) != 0;
  }
  EXPECT_EQ(wall_read_in_shadow, 0);
}

// The ray-caster's depth check through FrameSampler: a rig's depth, 25 mm and 1 degree beside the
// colour camera, agrees with the mesh along the colour rays once the calibration places the depth
// camera, and disagrees wherever the offset crosses an edge or a slanted surface when it does not.
TEST(DepthRegistration, TheRayCastersDepthCheckAgreesWithARigsDepthOnceItIsRegistered) {
  const auto room = MakeMeshScene(test::FurnishedRoom());
  const Eigen::Isometry3d world_from_color =
      test::LookFrom(Eigen::Vector3d(0.3, -1.4, 1.5), 1.2, -0.3);
  core::CameraCalibration c = ColorCamera(140);
  core::DepthCamera depth;
  depth.intrinsics = {160, 120, 155, 156, 80.5, 58.5, {}};
  depth.color_from_depth = Offset(0.025, 1, 0);
  c.depth_camera = depth;
  const cv::Mat depth_raw = test::RenderDepth(*room, PixelRayTable(depth.intrinsics),
                                              world_from_color * depth.color_from_depth);
  const cv::Mat color(120, 160, CV_8UC3, cv::Scalar(90, 100, 110));
  FrameSampler sampler(room, SurfaceSamplerParams{});
  const core::SampleCounts told = sampler.Sample(color, depth_raw, c, world_from_color).counts;
  core::CameraCalibration untold_calibration = c;
  untold_calibration.depth_camera.reset();
  const core::SampleCounts untold =
      sampler.Sample(color, depth_raw, untold_calibration, world_from_color).counts;
  const double hits = told.pixels - told.no_hit;
  EXPECT_LT(told.depth_mismatch, 0.005 * hits) << told.depth_mismatch << " of " << hits;
  EXPECT_GT(untold.depth_mismatch, 0.05 * hits) << untold.depth_mismatch << " of " << hits;
}

TEST(DepthRegistration, ARegisteredCameraIsPassedThroughAndBadMapsAreRefused) {
  core::CameraCalibration c = ColorCamera(100);
  cv::Mat depth(120, 160, CV_16UC1, cv::Scalar(5000));
  DepthRegistrar registrar;
  EXPECT_EQ(registrar.InColor(depth, c).data, depth.data);
  c.depth_camera = core::DepthCamera{c.intrinsics, Eigen::Isometry3d::Identity()};
  // The identity leaves a flat map as it was.
  EXPECT_EQ(cv::countNonZero(registrar.InColor(depth, c) != depth), 0);
  try {
    registrar.InColor(cv::Mat(100, 160, CV_16UC1, cv::Scalar(1)), c);
    FAIL() << "a map of the wrong size was registered";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("test.yaml"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("160x120"), std::string::npos) << e.what();
  }
  EXPECT_THROW(registrar.InColor(cv::Mat(120, 160, CV_32FC1, cv::Scalar(1)), c),
               std::invalid_argument);
  EXPECT_TRUE(registrar.InColor(cv::Mat(), c).empty());
}

TEST(DepthRegistration, ProjectionMatchesOpenCVsDistortionModels) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> xy(-0.6, 0.6), z(0.3, 5);
  for (const std::vector<double>& d : std::vector<std::vector<double>>{
           {},
           {0.1, -0.2, 0.001, 0.002},
           {0.1, -0.2, 0.001, 0.002, 0.05},
           {0.1, -0.2, 0.001, 0.002, 0.05, 0.01, -0.02, 0.005},
           {0.1, -0.2, 0.001, 0.002, 0.05, 0.01, -0.02, 0.005, 0.001, -0.002, 0.003, 0.0005}}) {
    const core::CameraIntrinsics k{640, 480, 525, 527, 319.5, 241.5, d};
    std::vector<cv::Point3d> points;
    for (int i = 0; i < 200; ++i) {
      const double depth = z(rng);
      points.emplace_back(xy(rng) * depth, xy(rng) * depth, depth);
    }
    std::vector<cv::Point2d> expected;
    const cv::Mat K = (cv::Mat_<double>(3, 3) << k.fx, 0, k.cx, 0, k.fy, k.cy, 0, 0, 1);
    cv::projectPoints(points, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), K, d, expected);
    for (size_t i = 0; i < points.size(); ++i) {
      const Eigen::Vector2d px =
          ProjectToPixel(k, Eigen::Vector3d(points[i].x, points[i].y, points[i].z));
      ASSERT_NEAR(px.x(), expected[i].x, 1e-9) << d.size() << " coefficients";
      ASSERT_NEAR(px.y(), expected[i].y, 1e-9) << d.size() << " coefficients";
    }
  }
}

}  // namespace
}  // namespace relume::geometry
