// Motion-blur weights against closed forms: a camera that slides sideways by d in dt, exposed
// for s, blurs a point at depth z over f d / z * s / dt pixels; a turn by a small angle a blurs
// every point by about f a * s / dt.
#include "lib/geometry/motion_blur.h"

#include <cmath>

#include <gtest/gtest.h>

#include "lib/core/param_error.h"
#include "lib/core/sample_flags.h"

namespace relume::geometry {
namespace {

core::CameraIntrinsics Lens() {
  core::CameraIntrinsics k;
  k.width = 640;
  k.height = 480;
  k.fx = k.fy = 500;
  k.cx = 319.5;
  k.cy = 239.5;
  return k;
}

// Points straight ahead of a camera at the origin looking along +z, at the given depths.
core::SurfaceSampleSet AheadAt(const std::vector<double>& depths_m) {
  core::SurfaceSampleSet s;
  for (double z : depths_m) {
    s.position_world.push_back(Eigen::Vector3f(0.1f, -0.05f, static_cast<float>(z)));
    s.normal_world.push_back(-Eigen::Vector3f::UnitZ());
    s.radiance_linear.push_back(Eigen::Vector3f::Constant(0.5f));
    s.pixel_index.push_back(static_cast<uint32_t>(s.pixel_index.size()));
    s.flags.push_back(0);
  }
  return s;
}

constexpr int64_t kFrameNs = 33'333'333;

TEST(MotionBlur, ASlideBlursEachPointByTheFocalTimesTheShiftOverItsDepth) {
  const Eigen::Isometry3d a = Eigen::Isometry3d::Identity();
  const Eigen::Isometry3d b(Eigen::Translation3d(0.01, 0, 0));
  const double dt = kFrameNs * 1e-9, s = 0.01;
  for (double z : {1.0, 2.0, 4.0}) {
    const Eigen::Vector3d x = b * Eigen::Vector3d(0, 0, z);
    EXPECT_NEAR(MotionBlurPx(x, a, b, Lens(), dt, s), 500 * 0.01 / z * s / dt, 1e-9) << z << " m";
  }
  const Eigen::Isometry3d turned(Eigen::AngleAxisd(0.002, Eigen::Vector3d::UnitY()));
  EXPECT_NEAR(MotionBlurPx(Eigen::Vector3d(0, 0, 3), a, turned, Lens(), dt, s),
              500 * 0.002 * s / dt, 1e-3 * 500 * 0.002 * s / dt);
  EXPECT_TRUE(std::isinf(MotionBlurPx(Eigen::Vector3d(0, 0, -1), a, b, Lens(), dt, s)));
}

TEST(MotionBlur, WeighsEachSampleByItsBlurAfterTheFirstFrame) {
  MotionBlurParams p;
  p.shutter_s = 0.01;
  p.half_weight_px = 2;
  MotionBlurWeigher w(p);
  const Eigen::Isometry3d still = Eigen::Isometry3d::Identity();
  core::SurfaceSampleSet first = AheadAt({1, 2});
  EXPECT_EQ(w.Weigh(still, 0, Lens(), 0, &first), 0);
  EXPECT_TRUE(first.weight.empty()) << "no motion known yet";

  // The camera slides 1 cm in a frame: the points of this frame, at 1 and 2 m ahead of it.
  const Eigen::Isometry3d slid(Eigen::Translation3d(0.01, 0, 0));
  core::SurfaceSampleSet s = AheadAt({1, 2, 1});
  for (auto& x : s.position_world) x = (slid * x.cast<double>()).cast<float>();
  s.weight = {1.0f, 0.5f, 1.0f};              // a grazing weight already there is multiplied
  s.flags[2] = core::kSampleRejectDepthEdge;  // a rejected one is left as it is
  w.Weigh(slid, kFrameNs, Lens(), 0, &s);
  const double scale = 0.01 / (kFrameNs * 1e-9);
  auto weight = [&](double z, double px_scale) {
    const double blur = 500 * 0.01 / z * px_scale;
    return 1 / (1 + blur * blur / 4);
  };
  EXPECT_NEAR(s.weight[0], weight(1, scale), 1e-5);
  EXPECT_NEAR(s.weight[1], 0.5 * weight(2, scale), 1e-5);
  EXPECT_EQ(s.weight[2], 1.0f);

  // A frame that reports its exposure is weighed by it, not by shutter_s.
  const Eigen::Isometry3d slid2(Eigen::Translation3d(0.02, 0, 0));
  core::SurfaceSampleSet r = AheadAt({1});
  r.position_world[0] = (slid2 * r.position_world[0].cast<double>()).cast<float>();
  w.Weigh(slid2, 2 * kFrameNs, Lens(), 0.004, &r);
  EXPECT_NEAR(r.weight[0], weight(1, 0.004 / (kFrameNs * 1e-9)), 1e-5);

  // However blurred, a sample counts min_weight: a 0.5 m slide in a frame, and a point behind
  // the last camera.
  const Eigen::Isometry3d far(Eigen::Translation3d(0.52, 0, 0));
  core::SurfaceSampleSet f = AheadAt({1, 1});
  for (auto& x : f.position_world) x = (far * x.cast<double>()).cast<float>();
  f.position_world[1] = (far * Eigen::Vector3d(0, 0, -0.5)).cast<float>();
  w.Weigh(far, 3 * kFrameNs, Lens(), 0, &f);
  EXPECT_NEAR(f.weight[0], p.min_weight, 1e-7);
  EXPECT_NEAR(f.weight[1], p.min_weight, 1e-7);

  // After a gap in the log the motion says nothing of the frame: left as it is.
  core::SurfaceSampleSet late = AheadAt({1});
  w.Weigh(still, 3 * kFrameNs + 500'000'000, Lens(), 0, &late);
  EXPECT_TRUE(late.weight.empty());
}

TEST(MotionBlur, IsOffWithoutAShutterAndRefusesABadOne) {
  MotionBlurWeigher off{MotionBlurParams{}};
  core::SurfaceSampleSet a = AheadAt({1}), b = AheadAt({1});
  off.Weigh(Eigen::Isometry3d::Identity(), 0, Lens(), 0.01, &a);
  off.Weigh(Eigen::Isometry3d(Eigen::Translation3d(0.05, 0, 0)), kFrameNs, Lens(), 0.01, &b);
  EXPECT_TRUE(b.weight.empty()) << "a reported exposure alone does not turn it on";
  MotionBlurParams bad;
  bad.shutter_s = -0.01;
  EXPECT_THROW(MotionBlurWeigher{bad}, core::ParamError);
  bad.shutter_s = NAN;
  EXPECT_THROW(MotionBlurWeigher{bad}, core::ParamError);
  bad = {};
  bad.half_weight_px = 0;
  EXPECT_THROW(MotionBlurWeigher{bad}, core::ParamError);
  bad = {};
  bad.min_weight = 0;
  EXPECT_THROW(MotionBlurWeigher{bad}, core::ParamError);
}

}  // namespace
}  // namespace relume::geometry
