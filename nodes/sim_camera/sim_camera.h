#pragma once
// sim_camera: a simulated RGB-D camera in a built-in scene file (lib/render/sim_scene.h), path-
// traced with its lamps and windows (lib/render/sim_path_tracer.h), with ground-truth poses.
// The embedded default scene's source: the README's main job needs no hardware and no download.
//
// The trajectory (lib/render/sim_trajectory.h) has two phases: first `learn_frames` frames circle
// the room's centre looking outwards, then the rest circle it looking inwards, at the table in the
// middle, where the demo places its virtual objects. Real-camera effects
// (lib/render/camera_effects.h) are each off until asked for.
//
//   outputs:  frame : RgbdFrame     sRGB colour (lamp and window saturate), 16-bit depth
//             pose  : PoseStamped   ground truth, same stamp
//   parameters:
//     scene : string (required)  scene file (YAML), world frame
//     rate_hz : double = 30 [Hz]  frame rate of stamps and pacing
//     frames : int = 60  frames to render
//     learn_frames : int = 30  frames of the outward-looking first phase
//     orbit_radius_m : double = 0.9 [m]  radius of the outward-looking circle
//     inner_radius_m : double = 1.5 [m]  radius of the inward-looking circle
//     height_m : double = 1.4 [m]  camera height
//     pace_swing : double = 0  the camera's speed swings between 1 -/+ this times its mean, as a
//                              hand-held camera's does; 0 = even
//     pace_period_frames : double = 30 [frames]  period of that swing
//     width : int = 320 [px]  image width
//     height : int = 240 [px]  image height
//     focal_px : double = 260 [px]  focal length
//     exposure : double = 1  linear = code / exposure
//     spp : int = 8  path samples per pixel
//     max_bounces : int = 3  bounces per path
//     shutter_s : double = 0 [s]  exposure time the camera moves through (motion blur),
//                                 centred on the frame's stamp; 0 = a still instant
//     target_m : list of double = [0, 0, 0.8] [m]  point the second phase looks at
//     ae_rate : double = 0  auto exposure: share of the step per frame
//     ae_target : double = 0.18  auto exposure: mean level aimed for
//     wb_drift : double = 0  white balance: red/blue swing
//     wb_period_frames : double = 90 [frames]  white balance: its period
//     depth_offset_m : double = 0 [m]  depth camera offset along x
//     depth_offset_deg : double = 0 [deg]  depth camera turn about y
//     depth_delay_s : double = 0 [s]  depth after colour
//     depth_noise : double = 0 [1/m]  depth sigma / z^2
//     depth_step : double = 0 [1/m]  depth quantum / z^2
//     edge_hole_m : double = 0 [m]  no depth beside larger jumps; 0 = off
//     dark_hole_level : double = 0  half the depth lost below this radiance; 0 = off
//     pose_drift_m : double = 0 [m]  pose random walk per frame
//     pose_drift_deg : double = 0 [deg]  pose random walk per frame
//     pose_jitter_m : double = 0 [m]  pose white noise
//     pose_jitter_deg : double = 0 [deg]  pose white noise
//     vignetting : double = 0  light lost at the image corners (1 - rho^2 falloff); 0 = off
//     jpeg_quality : int = 0  JPEG colour; 0 = lossless
//     effects_truth : string = ""  JSON file of each frame's true gain and pose error ('' = none)
//     report_exposure : bool = false  stamp each frame's exposure, as a UVC webcam reports it
//                                     (10 ms times the auto-exposure gain); false: none, as a
//                                     Kinect
//     report_depth_extrinsic : bool = false  the calibration gives the depth camera's pose
//                                            (color_from_depth), as a calibrated rig's does;
//                                            false: depth is declared registered to colour

#include <chrono>
#include <memory>
#include <string>

#include <nlohmann/json.hpp>

#include <Eigen/Geometry>

#include "lib/geometry/pixel_rays.h"
#include "lib/graph/node.h"
#include "lib/render/camera_effects.h"
#include "lib/render/sim_path_tracer.h"
#include "lib/render/sim_trajectory.h"
#include "msgs/pose_stamped.h"
#include "msgs/rgbd_frame.h"

namespace relume::nodes {

// What the node adds to the image and trajectory (render::SimImage, SimTrajectory) and the
// tracer.
struct SimCameraParams {
  double rate_hz = 30;
  // Off: the sequences the evaluation scores are of cameras that report no exposure (a
  // Kinect's, the 7-Scenes layout), and the learner's gain fit has to find it.
  bool report_exposure = false;
  // Off: the depth offset is an error the learner is not told of.
  bool report_depth_extrinsic = false;
  // Off: the sequences of the README's effect tables were recorded without motion blur.
  double shutter_s = 0;
  // Poses the shutter's time is sampled at: a pixel's path samples are stratified over them.
  static constexpr int kShutterInstants = 16;
};

class SimCamera : public graph::Node {
 public:
  explicit SimCamera(const graph::NodeConfig& config);
  void Start() override;
  bool Tick() override;
  // The pose of frame i (public for tests and the evaluation); between frames for a fractional i.
  Eigen::Isometry3d PoseAt(double i) const;
  void OnEndOfStream() override;

 private:
  std::string scene_path_;
  render::SimTrajectory trajectory_;
  double rate_hz_;
  render::SimRenderParams render_;
  double shutter_s_;
  std::shared_ptr<core::CameraCalibration> calibration_;
  graph::OutputPort<msgs::RgbdFrame>& frame_out_;
  graph::OutputPort<msgs::PoseStamped>& pose_out_;
  std::unique_ptr<render::SimPathTracer> tracer_;
  std::unique_ptr<geometry::PixelRayTable> rays_;
  std::unique_ptr<render::CameraEffects> effects_;
  std::string truth_path_;
  bool report_exposure_;
  bool report_depth_extrinsic_;
  nlohmann::json truth_ = nlohmann::json::array();
  int64_t index_ = 0;
  std::chrono::steady_clock::time_point t0_;
};

}  // namespace relume::nodes
