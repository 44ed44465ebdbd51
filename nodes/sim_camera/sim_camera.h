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
//   params:   scene (required)      scene file (YAML), world frame
//             frames (60), learn_frames (30), width (320 px), height (240 px), focal_px (260 px),
//             rate_hz (30 Hz), exposure (1.0), spp (8), max_bounces (3),
//             orbit_radius_m (0.9 m), inner_radius_m (1.5 m), height_m (1.4 m),
//             target_m ([0, 0, 0.8] m: what the second phase looks at)

#include <chrono>
#include <memory>

#include <Eigen/Geometry>

#include "lib/geometry/pixel_rays.h"
#include "lib/graph/node.h"
#include "lib/render/sim_path_tracer.h"
#include "msgs/pose_stamped.h"
#include "msgs/rgbd_frame.h"

namespace relume::nodes {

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
