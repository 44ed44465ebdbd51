#pragma once
// pose_tracker: camera poses for the learning graph.
//
//   mode "passthrough":  inputs prior : PoseStamped       outputs pose : PoseStamped (as given)
//   mode "mesh_icp":     inputs frame : RgbdFrame, and prior : PoseStamped unless prior = "none"
//                        outputs pose : PoseStamped, one per frame; status kLost when the ICP
//                        fails its loss test (downstream nodes skip the frame)
//     lib/geometry/frame_tracker.h: frame-to-mesh ICP from the best of the constant-velocity
//     prediction, the last good pose and (prior = "every") the prior. After a loss it keeps
//     trying from the last good pose, so it re-acquires when the camera comes back.
//   prior "first": the first ok pose on the prior input seeds the tracker; "every": each prior
//     pose is also a starting guess; "refine": each prior pose, with the last correction carried
//     to it, is the only guess, so a drifting SLAM or odometry pose is corrected against the
//     mesh; a result whose correction changed by more than max_correction_change is an alias and
//     refused, and a frame the depth cannot fix keeps its prior with the carried correction
//     (needs the depth registered to colour, or a calibration that places the depth camera);
//     "none": initial_pose seeds it.
//   A frame whose depth was taken apart from its colour (RgbdFrame::depth_stamp_ns: a log's own
//     depth stamps, a sim's depth_delay_s) is tracked at the depth's instant, from the guess
//     moved along the camera's motion (constant velocity over the last two poses), and its pose
//     is moved back to the colour's instant before it is published.
//   reseed_from_prior: after a loss, restart from the prior stream instead of waiting for the
//     camera to come back near the last good pose. relocalize: after a loss, search the whole room
//     (lib/geometry/relocalizer.h) every relocalize_every lost frames; a result is taken only when
//     no second, distinct pose explains the depth as well (symmetric rooms alias).
//   parameters:
//     mode : string = "passthrough"  'passthrough' or 'mesh_icp'
//     mesh : string = ""  room mesh (mesh_icp)
//     prior : string = "first"  'first', 'every', 'refine' or 'none'
//     initial_pose : list of double = [] [m, quaternion]  [tx, ty, tz, qx, qy, qz, qw] when prior =
//       none
//     min_inlier_ratio : double = 0.5  loss test: smallest inlier fraction
//     max_rms_m : double = 0.015 [m]  loss test: largest RMS
//     min_conditioning : double = 0  loss test: smallest eigenvalue ratio; below it the view cannot
//       fix the pose
//     max_correction_m : double = 0.5 [m]  loss test: largest move away from the starting guess
//     max_correction_deg : double = 30 [deg]  loss test: largest turn away from the starting guess
//     max_correction_change_m : double = 0.05 [m]  refine: largest change of the correction from
//       one frame to the next
//     max_correction_change_deg : double = 3 [deg]  refine: largest change of the correction's
//       turn from one frame to the next
//     reseed_from_prior : bool = false  after a loss, restart from the prior stream (an external
//       relocaliser)
//     relocalize : bool = false  after a loss, search the whole room for the pose
//     relocalize_every : int = 5 [frames]  lost frames between two searches

#include <deque>
#include <memory>
#include <optional>
#include <utility>

#include "lib/geometry/depth_registration.h"
#include "lib/geometry/embree_scene.h"
#include "lib/geometry/frame_tracker.h"
#include "lib/graph/node.h"
#include "lib/graph/stamp_pairer.h"
#include "msgs/pose_stamped.h"
#include "msgs/rgbd_frame.h"

namespace relume::nodes {

// What the node adds to geometry::FrameTrackerParams.
struct PoseTrackerNodeParams {
  std::string mode = "passthrough";
  std::string mesh;  // needed by mesh_icp
  std::string prior = "first";
};

class PoseTracker : public graph::Node {
 public:
  explicit PoseTracker(const graph::NodeConfig& config);
  void Start() override;
  void OnEndOfStream() override;

 private:
  void Track(const std::shared_ptr<const msgs::RgbdFrame>& frame, const msgs::PoseStamped* prior);
  // Two stamped poses, the latest last: a camera's velocity.
  struct PoseHistory {
    std::optional<std::pair<int64_t, Eigen::Isometry3d>> last, before;
    void Push(int64_t stamp_ns, const Eigen::Isometry3d& pose) {
      before = last;
      last = std::pair{stamp_ns, pose};
    }
    void Reset() {
      last.reset();
      before.reset();
    }
  };
  // The camera's motion from the colour's instant to the depth's, where they differ and the
  // history gives a velocity.
  std::optional<Eigen::Isometry3d> MotionToDepthTime(const msgs::RgbdFrame& frame,
                                                     const PoseHistory& history);

  std::string mode_, mesh_path_, prior_mode_;
  std::optional<Eigen::Isometry3d> initial_pose_;
  geometry::FrameTrackerParams params_;
  graph::OutputPort<msgs::PoseStamped>& pose_out_;
  graph::StampPairer<msgs::RgbdFrame, msgs::PoseStamped> pairer_;
  std::shared_ptr<geometry::EmbreeScene> scene_;
  std::unique_ptr<geometry::FrameTracker> tracker_;
  geometry::DepthRegistrar registrar_;
  // The camera's motion for a frame whose depth was taken apart from its colour
  // (RgbdFrame::depth_stamp_ns): refining, the given poses at their stamps; tracking, the poses
  // ICP found, each at the instant of the depth it was found from.
  PoseHistory prior_history_, icp_history_;
  uint64_t delayed_ = 0, delay_corrected_ = 0;
};

}  // namespace relume::nodes
