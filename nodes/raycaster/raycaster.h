#pragma once
// raycaster: RgbdFrame + PoseStamped -> SurfaceSamples. Casts a ray through each used pixel onto
// the known mesh (lib/geometry/surface_sampler.h); rejected pixels keep their flags.
//
//   inputs:   frame : RgbdFrame, pose : PoseStamped   paired by equal stamps
//   outputs:  samples : SurfaceSamples   one per frame; empty with the pose's status when the
//                                        pose is not ok (lockstep contract)
//   params:   mesh (required)             room mesh (PLY, OBJ, glTF), world frame
//             pixel_stride (1 px), roi ([] = whole image, else [x, y, width, height] px)
//             check_depth (true), depth_tolerance_m (0.02 m), depth_tolerance_rel (0.02)
//             grazing_limit_deg (80 deg)

#include <memory>

#include "lib/geometry/frame_sampler.h"
#include "lib/graph/node.h"
#include "lib/graph/stamp_pairer.h"
#include "msgs/pose_stamped.h"
#include "msgs/rgbd_frame.h"
#include "msgs/surface_samples.h"

namespace relume::nodes {

class Raycaster : public graph::Node {
 public:
  explicit Raycaster(const graph::NodeConfig& config);
  void Start() override;
  void OnEndOfStream() override;

 private:
  void Process(const std::shared_ptr<const msgs::RgbdFrame>& frame,
               const std::shared_ptr<const msgs::PoseStamped>& pose);

  std::string mesh_path_;
  geometry::SurfaceSamplerParams params_;
  graph::OutputPort<msgs::SurfaceSamples>& samples_out_;
  graph::StampPairer<msgs::RgbdFrame, msgs::PoseStamped> pairer_;
  std::unique_ptr<geometry::FrameSampler> sampler_;
  core::SampleCounts totals_;
  uint64_t frames_ = 0, skipped_ = 0;
};

}  // namespace relume::nodes
