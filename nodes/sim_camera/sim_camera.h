#pragma once
// sim_camera: a simulated RGB-D camera in a built-in scene file (lib/render/sim_scene.h), path-
// traced with its lamps and windows (lib/render/sim_path_tracer.h), with ground-truth poses.
// The embedded default scene's source: the README's main job needs no hardware and no download.
//
// The trajectory has two phases: first `learn_frames` frames circle the room's centre looking
// outwards, up and down (walls, ceiling, lamp, floor), then the rest circle it looking inwards,
// at the table in the middle, where the demo places its virtual objects.
//
//   outputs:  frame : RgbdFrame     sRGB colour (lamp and window saturate), 16-bit depth
//             pose  : PoseStamped   ground truth, same stamp
//   parameters:
//     scene : string (required)  scene file (YAML), world frame
//     frames : int = 60  frames to render
//     learn_frames : int = 30  frames of the outward-looking first phase
//     rate_hz : double = 30 [Hz]  frame rate of stamps and pacing
//     orbit_radius_m : double = 0.9 [m]  radius of the outward-looking circle
//     inner_radius_m : double = 1.5 [m]  radius of the inward-looking circle
//     height_m : double = 1.4 [m]  camera height
//     width : int = 320 [px]  image width
//     height : int = 240 [px]  image height
//     focal_px : double = 260 [px]  focal length
//     exposure : double = 1  linear = code / exposure
//     spp : int = 8  path samples per pixel
//     max_bounces : int = 3  bounces per path
//     target_m : list of double = [0, 0, 0.8] [m]  point the second phase looks at

#include <chrono>
#include <memory>

#include <Eigen/Geometry>

#include "lib/geometry/pixel_rays.h"
#include "lib/graph/node.h"
#include "lib/render/sim_path_tracer.h"
#include "msgs/pose_stamped.h"
#include "msgs/rgbd_frame.h"

namespace relume::nodes {

struct SimCameraParams {
  int64_t frames = 60, learn_frames = 30;
  double rate_hz = 30;
  double orbit_radius_m = 0.9, inner_radius_m = 1.5, height_m = 1.4;
  int width = 320, height = 240;
  double focal_px = 260;
  std::vector<double> target_m = {0, 0, 0.8};
};

class SimCamera : public graph::Node {
 public:
  explicit SimCamera(const graph::NodeConfig& config);
  void Start() override;
  bool Tick() override;
  // The pose of frame i (public for tests and the evaluation).
  Eigen::Isometry3d PoseAt(int64_t i) const;

 private:
  std::string scene_path_;
  int64_t frames_, learn_frames_;
  double rate_hz_, orbit_radius_m_, inner_radius_m_, height_m_;
  Eigen::Vector3d target_m_;
  render::SimRenderParams render_;
  std::shared_ptr<core::CameraCalibration> calibration_;
  graph::OutputPort<msgs::RgbdFrame>& frame_out_;
  graph::OutputPort<msgs::PoseStamped>& pose_out_;
  std::unique_ptr<render::SimPathTracer> tracer_;
  std::unique_ptr<geometry::PixelRayTable> rays_;
  int64_t index_ = 0;
  std::chrono::steady_clock::time_point t0_;
};

}  // namespace relume::nodes
