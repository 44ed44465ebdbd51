#pragma once
// sim_camera: a simulated RGB-D camera circling inside a mesh lit by a point lamp
// (lib/render/direct_light_sim.h), with its ground-truth poses. The embedded default scene's
// source: the README's main job needs no hardware and no download.
//
//   outputs:  frame : RgbdFrame     sRGB colour (saturating at the lamp's hot spots), 16-bit depth
//             pose  : PoseStamped   ground truth, same stamp
//   params:   mesh (required)       scene mesh, world frame
//             frames (60), width (320 px), height (240 px), focal_px (260 px), rate_hz (30 Hz)
//             orbit_radius_m (0.9 m), height_m (1.4 m), exposure (1.0)

#include <memory>

#include "lib/geometry/embree_scene.h"
#include "lib/geometry/pixel_rays.h"
#include "lib/graph/node.h"
#include "lib/render/direct_light_sim.h"
#include "msgs/pose_stamped.h"
#include "msgs/rgbd_frame.h"

namespace relume::nodes {

class SimCamera : public graph::Node {
 public:
  explicit SimCamera(const graph::NodeConfig& config);
  void Start() override;
  bool Tick() override;

 private:
  std::string mesh_path_;
  int64_t frames_;
  double rate_hz_, orbit_radius_m_, height_m_;
  std::shared_ptr<io::CameraCalibration> calibration_;
  graph::OutputPort<msgs::RgbdFrame>& frame_out_;
  graph::OutputPort<msgs::PoseStamped>& pose_out_;
  std::shared_ptr<geometry::EmbreeScene> scene_;
  std::unique_ptr<geometry::PixelRayTable> rays_;
  render::PointLamp lamp_;
  int64_t index_ = 0;
  std::chrono::steady_clock::time_point t0_;
};

}  // namespace relume::nodes
