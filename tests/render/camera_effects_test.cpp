// The sim camera's real-camera effects against their closed forms: the auto-exposure loop's
// geometric approach, depth noise growing with z^2, disparity steps, holes beside depth edges,
// vignetting.
#include "lib/render/camera_effects.h"

#include <cmath>

#include <gtest/gtest.h>

#include "lib/geometry/embree_scene.h"

namespace relume::render {
namespace {

std::shared_ptr<geometry::EmbreeScene> Scene(const core::TriangleMesh& m) {
  auto s =
      std::make_shared<geometry::EmbreeScene>(std::make_shared<const geometry::EmbreeDevice>());
  s->AddMesh(m);
  s->Commit();
  return s;
}

core::CameraCalibration Calib() {
  core::CameraCalibration c;
  c.intrinsics = {160, 120, 150, 150, 79.5, 59.5, {}};
  return c;
}

// A grey frame of linear radiance 0.1: the loop aims at 0.3, so the gain it wants is 3, and each
// frame takes ae_rate of the remaining way in log space: g_k = 3^(1 - (1 - rate)^k). The first
// frame is taken at the gain the camera started with.
TEST(CameraEffects, AutoExposureApproachesItsTargetGeometricallyAndLags) {
  CameraEffectsParams p;
  p.ae_rate = 0.3;
  p.ae_target = 0.3;
  CameraEffects e(p);
  const cv::Mat grey(120, 160, CV_32FC3, cv::Scalar(0.1, 0.1, 0.1));
  for (int k = 0; k < 20; ++k) {
    const Eigen::Vector3d g = e.NextGain(grey, 1.0, k);
    const double expected = std::pow(3.0, 1 - std::pow(0.7, k));
    EXPECT_NEAR(g[0], expected, 1e-6 * expected) << "frame " << k;  // 0.1f is not 0.1
    EXPECT_EQ(g[0], g[2]) << "no white-balance drift asked for";
  }
  // The codes carry the gain: a code of 0.1 * 3 after 20 frames, as the response encodes it.
  const core::CameraCalibration c = Calib();
  const cv::Mat codes = e.Encode(grey, c, e.NextGain(grey, 1.0, 20));
  EXPECT_NEAR(codes.at<cv::Vec3b>(60, 80)[1], c.response.ToCode(0.3f), 1);
}

TEST(CameraEffects, WhiteBalanceSwingsRedAgainstBlue) {
  CameraEffectsParams p;
  p.wb_drift = 0.05;
  p.wb_period_frames = 40;
  CameraEffects e(p);
  const cv::Mat grey(120, 160, CV_32FC3, cv::Scalar(0.1, 0.1, 0.1));
  const Eigen::Vector3d g = e.NextGain(grey, 1.0, 10);  // a quarter period: the swing's peak
  EXPECT_NEAR(g[0], 1.05, 1e-12);
  EXPECT_NEAR(g[1], 1.0, 1e-12);
  EXPECT_NEAR(g[2], 0.95, 1e-12);
}

// A wall 2 m ahead: sigma_z = k z^2 (8 mm at k = 0.002), and with a disparity step every depth
// is a multiple of q z^2.
TEST(CameraEffects, DepthNoiseGrowsWithZSquaredAndQuantisesToDisparitySteps) {
  core::TriangleMesh wall;
  wall.vertices = {{-20, -20, 2}, {20, -20, 2}, {20, 20, 2}, {-20, 20, 2}};
  wall.triangles = {{0, 1, 2}, {0, 2, 3}};
  const auto room = Scene(wall);
  core::CameraCalibration c = Calib();
  c.depth_scale = 10000;
  const geometry::PixelRayTable rays(c.intrinsics);
  CameraEffectsParams p;
  p.depth_noise = 0.002;
  const cv::Mat none;
  cv::Mat raw = CameraEffects(p).Depth(*room, rays, c, Eigen::Isometry3d::Identity(), none, 3);
  double sum = 0, sq = 0;
  int n = 0;
  for (int v = 0; v < raw.rows; ++v) {
    for (int u = 0; u < raw.cols; ++u) {
      const double z = raw.at<uint16_t>(v, u) / c.depth_scale;
      sum += z;
      sq += z * z;
      ++n;
    }
  }
  const double mean = sum / n, sigma = std::sqrt(sq / n - mean * mean);
  EXPECT_NEAR(mean, 2.0, 0.001);
  EXPECT_NEAR(sigma, 0.008, 0.0008) << "k z^2 = 0.002 * 4";
  p.depth_noise = 0;
  p.depth_step = 0.005;  // 2 cm steps at 2 m
  raw = CameraEffects(p).Depth(*room, rays, c, Eigen::Isometry3d::Identity(), none, 3);
  EXPECT_EQ(raw.at<uint16_t>(60, 80), 2 * 10000);
  // 2.007 m: the nearest multiple of 0.005 z^2 (about 0.0201 m) is 100 steps, 2.014 m.
  const Eigen::Isometry3d back(Eigen::Translation3d(0, 0, -0.007));
  raw = CameraEffects(p).Depth(*room, rays, c, back, none, 3);
  const double z = 2.007, q = 0.005 * z * z;
  EXPECT_EQ(raw.at<uint16_t>(60, 80), std::lround(q * std::round(z / q) * 10000));
  EXPECT_NE(raw.at<uint16_t>(60, 80), 20070) << "quantised, not the true depth";
}

// A step in depth at the image's centre column: with edge holes on, the readings on both sides
// of it are lost, and nowhere else.
TEST(CameraEffects, EdgeHolesAreBesideTheStepOnly) {
  core::TriangleMesh step;  // x < 0 at 3 m, x >= 0 at 2 m
  step.vertices = {{-20, -20, 3}, {0, -20, 3},  {0, 20, 3},  {-20, 20, 3},
                   {0, -20, 2},   {20, -20, 2}, {20, 20, 2}, {0, 20, 2}};
  step.triangles = {{0, 1, 2}, {0, 2, 3}, {4, 5, 6}, {4, 6, 7}};
  const auto room = Scene(step);
  core::CameraCalibration c = Calib();
  c.intrinsics.cx = 79.75;  // the step falls between columns 79 and 80
  const geometry::PixelRayTable rays(c.intrinsics);
  CameraEffectsParams p;
  p.edge_hole_m = 0.1;
  const cv::Mat raw =
      CameraEffects(p).Depth(*room, rays, c, Eigen::Isometry3d::Identity(), cv::Mat(), 0);
  for (int u = 0; u < raw.cols; ++u) {
    const bool hole = raw.at<uint16_t>(60, u) == 0;
    EXPECT_EQ(hole, u == 79 || u == 80) << u;
  }
}

// A grey frame through a lens with vignetting k: the codes at the principal point are the
// frame's, those at a corner (rho = 1) carry 1 - k of its light, and halfway out 1 - k / 4.
TEST(CameraEffects, VignettingTakesLightAwayWithTheSquareOfTheDistanceFromTheCentre) {
  CameraEffectsParams p;
  p.vignetting = 0.3;
  CameraEffects e(p);
  EXPECT_TRUE(e.any_colour());
  const core::CameraCalibration c = Calib();
  const cv::Mat grey(120, 160, CV_32FC3, cv::Scalar(0.4, 0.4, 0.4));
  const cv::Mat codes = e.Encode(grey, c, Eigen::Vector3d::Ones());
  EXPECT_EQ(codes.at<cv::Vec3b>(60, 80)[1],
            c.response.ToCode(0.4f * float(Vignetting(0.3, c.intrinsics, 80, 60))));
  EXPECT_NEAR(Vignetting(0.3, c.intrinsics, 79.5, 59.5), 1, 1e-12);
  EXPECT_NEAR(Vignetting(0.3, c.intrinsics, 79.5 - 80, 59.5 - 60), 0.7, 1e-12);
  EXPECT_NEAR(Vignetting(0.3, c.intrinsics, 79.5 + 40, 59.5 + 30), 1 - 0.3 / 4, 1e-12);
  EXPECT_EQ(codes.at<cv::Vec3b>(0, 0)[0],
            c.response.ToCode(0.4f * float(Vignetting(0.3, c.intrinsics, 0, 0))));
  EXPECT_LT(codes.at<cv::Vec3b>(0, 0)[0] + 10, codes.at<cv::Vec3b>(60, 80)[0]);
  cv::Mat radiance = grey.clone();
  ApplyVignetting(0.3, c.intrinsics, &radiance);
  EXPECT_FLOAT_EQ(radiance.at<cv::Vec3f>(119, 159)[2],
                  0.4f * float(Vignetting(0.3, c.intrinsics, 159, 119)));
}

TEST(CameraEffects, BadParametersAreNamed) {
  CameraEffectsParams p;
  p.ae_rate = 2;
  try {
    CameraEffects e(p);
    FAIL() << "accepted ae_rate = 2";
  } catch (const std::invalid_argument& err) {
    EXPECT_NE(std::string(err.what()).find("ae_rate"), std::string::npos) << err.what();
  }
  p = {};
  p.jpeg_quality = 101;
  EXPECT_THROW(CameraEffects{p}, std::invalid_argument);
  p = {};
  p.vignetting = 1;
  EXPECT_THROW(CameraEffects{p}, std::invalid_argument);
}

}  // namespace
}  // namespace relume::render
