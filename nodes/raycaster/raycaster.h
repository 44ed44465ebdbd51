#pragma once
// raycaster: RgbdFrame + PoseStamped -> SurfaceSamples. Casts a ray through each used pixel onto
// the known mesh (lib/geometry/frame_sampler.h); rejected pixels keep their flags. Its defaults
// are geometry::SurfaceSamplerParams' and geometry::MotionBlurParams' (lib/geometry/motion_blur.h).
//
//   inputs:
//     mesh : RoomMesh  only with mesh_topic: the mesh as it grows (mesh_fusion); each new one
//                      replaces the last, from the next frame on
//     frame : RgbdFrame  paired with the pose by equal stamps; a reported exposure_s scales its
//                        radiance to the first one reported (lib/geometry/frame_sampler.h)
//     pose : PoseStamped  the camera pose per frame
//   outputs:
//     samples : SurfaceSamples  one per frame; empty with the pose's status when the pose is not
//                               ok (lockstep contract), and kUninitialized before the first mesh
//   parameters:
//     mesh_topic : bool = false  take the mesh from the 'mesh' input (a mesh_fusion node) instead
//       of the mesh file
//     mesh : string (required)  room mesh, world frame
//     pixel_stride : int = 1 [px]  use every n-th pixel
//     roi : list of double = [] [px]  [x, y, width, height]; [] = all
//     check_depth : bool = true  reject hits the depth disagrees with
//     depth_tolerance_m : double = 0.02 [m]  absolute depth tolerance
//     depth_tolerance_rel : double = 0.02  depth tolerance per metre of depth
//     grazing_limit_deg : double = 80 [deg]  largest view-to-normal angle
//     grazing_weight_deg : double = 90 [deg]  beyond this view angle a sample counts
//       cos(angle)/cos(this); 90 = off
//     depth_edge_px : int = 0 [px]  reject pixels this near a depth jump; 0 = off
//     depth_edge_rel : double = 0.1  a depth jump, per metre of depth
//     saturation_edge_px : int = 2 [px]  reject saturated pixels this near a far darker one (a
//       source's blur); 0 = off
//     saturation_edge_dark : double = 0.15  far darker: below this share of the top code's
//       radiance
//     shutter_s : double = 0 [s]  the colour camera's exposure time (a frame's reported one
//       where it has one): samples count less the more the camera's motion blurs them; 0 = off
//     blur_half_weight_px : double = 2 [px]  the blur at which a sample counts half
//     blur_min_weight : double = 0.05  the least a blurred sample counts

#include <memory>
#include <vector>

#include "lib/geometry/frame_sampler.h"
#include "lib/geometry/motion_blur.h"
#include "lib/graph/message_pool.h"
#include "lib/graph/node.h"
#include "lib/graph/stamp_pairer.h"
#include "msgs/pose_stamped.h"
#include "msgs/rgbd_frame.h"
#include "msgs/room_mesh.h"
#include "msgs/surface_samples.h"

namespace relume::nodes {

class Raycaster : public graph::Node {
 public:
  explicit Raycaster(const graph::NodeConfig& config);
  void Start() override;
  void OnEndOfStream() override;

 private:
  void OnMesh(const std::shared_ptr<const msgs::RoomMesh>& mesh);
  void Process(const std::shared_ptr<const msgs::RgbdFrame>& frame,
               const std::shared_ptr<const msgs::PoseStamped>& pose);

  bool mesh_topic_;
  std::string mesh_path_;
  geometry::SurfaceSamplerParams params_;
  graph::OutputPort<msgs::SurfaceSamples>& samples_out_;
  graph::StampPairer<msgs::RgbdFrame, msgs::PoseStamped> pairer_;
  std::unique_ptr<geometry::FrameSampler> sampler_;
  std::unique_ptr<geometry::MotionBlurWeigher> blur_;
  std::vector<double> blur_px_;  // each weighed frame's median blur
  // Frames' samples, written over once every consumer has let go of them. As many as are ever
  // held at once are kept: a learner's queue holds 4, and lockstep runs one frame ahead.
  graph::MessagePool<msgs::SurfaceSamples> pool_{8};
  core::SampleCounts totals_;
  uint64_t frames_ = 0, skipped_ = 0;
  uint64_t mesh_version_ = 0, meshes_ = 0, no_mesh_ = 0;
};

}  // namespace relume::nodes
