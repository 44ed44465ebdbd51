#pragma once
// CameraEffects: what a real RGB-D camera does to the sim camera's clean frames, each effect with
// its own parameter (0 = off) and its truth kept, so that tests and evaluations can check that
// learning holds up under it and that what it recovers (the per-frame gain) is right.
//   - auto exposure: a gain that moves toward the one that brings the frame's mean luminance to a
//     target, a share of the way per frame (so it lags behind the scene's brightness);
//   - white-balance drift: red and blue gains swinging in opposite directions;
//   - colour-depth misregistration: the depth seen from a camera offset from the colour camera
//     (extrinsic error) and a little later (a time offset between the streams);
//   - Kinect-like depth: noise and disparity quantisation growing with z^2, no reading beside depth
//     edges and on dark surfaces;
//   - pose noise: the poses handed on drift (a random walk) and jitter, as a SLAM system's do;
//   - vignetting: the lens passes less light away from the image centre;
//   - lossy colour: JPEG.

#include <cstdint>
#include <random>

#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "lib/core/camera_calibration.h"
#include "lib/geometry/embree_scene.h"
#include "lib/geometry/pixel_rays.h"

namespace relume::render {

struct CameraEffectsParams {
  double ae_rate = 0;       // share of the way to the target gain per frame, in [0, 1]; 0 = off
  double ae_target = 0.18;  // mean exposed linear luminance the loop aims for
  double ae_min_gain = 0.25, ae_max_gain = 4;
  double wb_drift = 0;  // red and blue gains 1 +- wb_drift sin(2 pi frame / wb_period_frames)
  double wb_period_frames = 90;
  double depth_offset_m = 0;    // the depth camera's offset along the colour camera's x axis
  double depth_offset_deg = 0;  // and its rotation about the colour camera's y axis
  double depth_delay_s = 0;     // depth taken this much after colour
  double depth_noise = 0;       // sigma_z = depth_noise z^2 (per metre)
  double depth_step = 0;        // depth quantised to steps of depth_step z^2 (disparity)
  double edge_hole_m = 0;       // readings beside a jump larger than this are lost; 0 = none
  double dark_hole_level = 0;   // half the readings on surfaces darker than this are lost
  double pose_drift_m = 0, pose_drift_deg = 0;    // random-walk step per frame (sigma)
  double pose_jitter_m = 0, pose_jitter_deg = 0;  // white noise per frame (sigma)
  // V(rho) = 1 - vignetting rho^2, rho the distance from the principal point over the image's
  // half diagonal: at 0.3 the corners get 70 % of the centre's light, as a webcam's or a
  // Kinect's colour camera gives them.
  double vignetting = 0;
  int jpeg_quality = 0;  // 1..100; 0 = lossless
  uint64_t seed = 5;
};

// Throws std::invalid_argument naming the first unusable field.
void Validate(const CameraEffectsParams& p);

// The share of light the lens passes at pixel (u, v) (CameraEffectsParams::vignetting).
double Vignetting(double vignetting, const core::CameraIntrinsics& k, double u, double v);
// Multiplies each pixel of radiance_bgr (CV_32FC3) by it.
void ApplyVignetting(double vignetting, const core::CameraIntrinsics& k, cv::Mat* radiance_bgr);

// What one frame's effects were: the truth for what a learner recovers.
struct CameraEffectsTruth {
  Eigen::Vector3d gain_rgb = Eigen::Vector3d::Ones();  // code = response(exposure gain L)
  Eigen::Isometry3d color_from_depth = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d reported_from_true = Eigen::Isometry3d::Identity();  // pose error
};

class CameraEffects {
 public:
  explicit CameraEffects(const CameraEffectsParams& p);

  bool any_colour() const;
  bool any_depth() const;
  bool any_pose() const;
  const CameraEffectsParams& params() const { return p_; }

  // The frame's colour gain (auto exposure times white balance), then the loop's step toward
  // the gain that this frame's radiance (linear BGR, before exposure) asks for: the step shows
  // in the next frame, as a camera's does.
  Eigen::Vector3d NextGain(const cv::Mat& radiance_bgr, double exposure, int64_t frame);
  // Camera codes (BGR) of radiance_bgr at exposure * gain, JPEG-compressed when asked.
  cv::Mat Encode(const cv::Mat& radiance_bgr, const core::CameraCalibration& calib,
                 const Eigen::Vector3d& gain_rgb) const;
  // Raw depth as the depth camera at world_from_depth sees the room, stored on the colour
  // camera's pixel grid (a registration that assumes the cameras coincide), with noise,
  // quantisation and holes. radiance_bgr (the colour frame's) marks dark surfaces.
  cv::Mat Depth(const geometry::EmbreeScene& room, const geometry::PixelRayTable& rays,
                const core::CameraCalibration& calib, const Eigen::Isometry3d& world_from_depth,
                const cv::Mat& radiance_bgr, int64_t frame) const;
  // Where the depth camera sits in the colour camera's frame.
  Eigen::Isometry3d ColorFromDepth() const;
  // The pose handed on for the true one; advances the drift.
  Eigen::Isometry3d NextReportedPose(const Eigen::Isometry3d& world_from_camera);

 private:
  CameraEffectsParams p_;
  double ae_gain_ = 1;
  bool ae_started_ = false;
  std::mt19937_64 pose_rng_;
  Eigen::Vector3d drift_t_ = Eigen::Vector3d::Zero(), drift_r_ = Eigen::Vector3d::Zero();
};

}  // namespace relume::render
