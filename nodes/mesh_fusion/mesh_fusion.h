#pragma once
// mesh_fusion: RgbdFrame + PoseStamped -> RoomMesh. Fuses each frame into a TSDF volume
// (lib/geometry/tsdf_fusion.h, Open3D's ScalableTSDFVolume) and publishes the room mesh as it
// grows, for a raycaster with mesh_topic: true; at the end it writes the final mesh. Its defaults
// are geometry::TsdfFusionParams'.
//
//   inputs:
//     frame : RgbdFrame  paired with the pose by equal stamps
//     pose : PoseStamped  the camera pose per frame; frames whose pose is not ok are skipped
//   outputs:
//     mesh : RoomMesh  one per frame (lockstep contract): a new mesh after the first fused frame
//                      and every publish_every fused frames after it, else the last one again
//                      (null before the first); the final mesh once more at the end when new
//   parameters:
//     voxel_m : double = 0.01 [m]  voxel edge
//     sdf_trunc_voxels : double = 4  truncation distance, in voxels
//     depth_max_m : double = 4 [m]  readings beyond are left out
//     depth_stride : int = 4 [px]  readings used to find the blocks a frame touches
//     max_memory_mb : double = 0 [MB]  the volume's limit; 0 = what the machine has available
//     outlier_k : int = 0  statistical outlier removal (PCL) on each depth map before fusion: the
//       neighbours each reading is compared with; 0 = off
//     outlier_std : double = 2  readings farther than this many standard deviations from their
//       neighbours' mean distance are removed
//     outlier_stride : int = 2 [px]  the filter looks at every n-th reading (the others keep
//       the verdict of the nearest one it looked at)
//     simplify : string = "final"  'final' (the mesh written and published at the end), 'always'
//       (every published mesh too) or 'never': vertex clustering and quadric collapse
//       (lib/geometry/mesh_simplify.h)
//     simplify_cluster_m : double = 0.02 [m]  vertex-clustering cell; 0 = none
//     simplify_error_m : double = 0.001 [m]  largest surface displacement of a collapse; 0 = no
//       collapse
//     publish_every : int = 10 [frames]  fused frames between two published meshes; 0 = only the
//       last
//     out : string = ""  PLY file for the final mesh ('' = none)
//
// A stream that ends with no frame fused (no depth, or every pose lost) fails, saying which.

#include <memory>
#include <string>

#include "lib/geometry/depth_outlier_filter.h"
#include "lib/geometry/depth_registration.h"
#include "lib/geometry/mesh_simplify.h"
#include "lib/geometry/tsdf_fusion.h"
#include "lib/graph/node.h"
#include "lib/graph/stamp_pairer.h"
#include "msgs/pose_stamped.h"
#include "msgs/rgbd_frame.h"
#include "msgs/room_mesh.h"

namespace relume::nodes {

struct MeshFusionNodeParams {
  std::string simplify = "final";
  int publish_every = 10;
  std::string out;
};

class MeshFusionNode : public graph::Node {
 public:
  explicit MeshFusionNode(const graph::NodeConfig& config);
  void OnEndOfStream() override;

 private:
  void Process(const std::shared_ptr<const msgs::RgbdFrame>& frame,
               const std::shared_ptr<const msgs::PoseStamped>& pose);
  void ExtractNew(bool final_mesh);

  geometry::TsdfFusionParams params_;
  geometry::DepthOutlierParams outlier_;
  geometry::MeshSimplifyParams simplify_;
  MeshFusionNodeParams node_;
  graph::OutputPort<msgs::RoomMesh>& mesh_out_;
  graph::StampPairer<msgs::RgbdFrame, msgs::PoseStamped> pairer_;
  std::unique_ptr<geometry::TsdfFusion> fusion_;
  geometry::DepthRegistrar registrar_;
  std::shared_ptr<const core::TriangleMesh> mesh_;
  uint64_t version_ = 0, frames_ = 0, lost_ = 0, no_depth_ = 0, since_publish_ = 0;
  uint64_t outliers_removed_ = 0;
  double fuse_ms_ = 0, filter_ms_ = 0, extract_ms_ = 0, simplify_ms_ = 0;
  size_t raw_triangles_ = 0;
  msgs::Header last_header_;
};

}  // namespace relume::nodes
