#pragma once
// FrameTracker: frame-to-mesh tracking of one camera stream, with loss detection and recovery.
//
// Each frame runs ICP (mesh_icp.h) from the best of its starting guesses: the constant-velocity
// prediction and the last good pose; before the first good pose (or, with reseed, after a loss)
// the prior alone; with prior_every the prior is always one more guess. A result that ends more
// than max_correction away from its guess has usually slid into an alias and is no pose. After a
// loss the velocity is forgotten; with relocalize, the whole room is searched (relocalizer.h) on
// the first lost frame and every relocalize_every-th after.
//
// With refine_prior, the tracker corrects an outside pose instead of tracking, so a SLAM or
// odometry pose that drifts is pulled back onto the mesh frame by frame, and the directions a
// view leaves free stay where the prior put them. Each prior is ICP's only guess, and a result
// beyond max_correction of it is no pose. Drift changes slowly, so the correction found last
// (world-side: refined = correction * prior) is carried to the next prior: a result further than
// max_correction_change from that has slid into an alias of the view (or the depth is not this
// frame's), and is no pose either, unless kConfirmJump frames in a row jump to the same
// correction: then the prior itself jumped (a SLAM loop closure), and the new correction is
// taken. A frame the depth cannot fix keeps its prior with the carried correction; after
// kMaxCarried of those in a row the correction is forgotten. (Accepting, after a jump, a result
// within the change bound of the prior as it came was tried as the way back; a prior a degree
// off let a misassociated depth 8 cm away through.) The depth must be registered to colour and
// taken at the prior's instant (pose_tracker sees to both).

#include <memory>
#include <optional>

#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "lib/geometry/embree_scene.h"
#include "lib/geometry/mesh_icp.h"
#include "lib/geometry/pixel_rays.h"
#include "lib/geometry/relocalizer.h"

namespace relume::geometry {

struct FrameTrackerParams {
  IcpParams icp;
  double max_correction_m = 0.5;
  double max_correction_deg = 30.0;
  bool prior_every = false;   // each prior is a guess too, not only the first
  bool refine_prior = false;  // each prior is the only guess; kept where ICP fails
  // refine_prior: the most a frame's correction may move from the last one carried to it.
  double max_correction_change_m = 0.05;
  double max_correction_change_deg = 3.0;
  bool reseed = false;  // after a loss, restart from the prior
  bool relocalize = false;
  int relocalize_every = 5;
};

enum class TrackState { kOk, kLost, kUninitialized };

struct TrackResult {
  TrackState state = TrackState::kUninitialized;
  Eigen::Isometry3d world_from_camera = Eigen::Isometry3d::Identity();
  bool relocalized = false;
  bool refined = false;  // refine_prior: ICP moved the prior (false: the prior as it came)
};

struct TrackerCounts {
  uint64_t tracked = 0, lost = 0, uninitialized = 0;
  uint64_t searches = 0, relocalized = 0, ambiguous = 0;
  uint64_t refined = 0, kept_prior = 0;  // refine_prior's frames, of the tracked
  uint64_t jumps = 0;                    // refine_prior: frames whose ICP fit but jumped, refused
};

class FrameTracker {
 public:
  FrameTracker(const EmbreeScene& scene, FrameTrackerParams params);
  // prior: a pose from outside (a log, another tracker), if this frame has one.
  TrackResult Track(const cv::Mat& depth_raw, double depth_scale,
                    const core::CameraIntrinsics& intrinsics,
                    const std::optional<Eigen::Isometry3d>& prior);
  const TrackerCounts& counts() const { return counts_; }

 private:
  TrackResult Refine(const cv::Mat& depth_raw, double depth_scale,
                     const std::optional<Eigen::Isometry3d>& prior);
  // Whether ICP from `guess` ended within max_correction of it (or of the given bounds).
  bool WithinCorrection(const Eigen::Isometry3d& guess, const IcpResult& r) const;
  // Whether b lies within max_m and max_deg of a.
  static bool Near(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b, double max_m,
                   double max_deg);
  // refine_prior: the pose ICP from guess finds, if it passes the loss test.
  std::optional<Eigen::Isometry3d> FitFrom(const cv::Mat& depth_raw, double depth_scale,
                                           const Eigen::Isometry3d& guess);

  const EmbreeScene& scene_;
  FrameTrackerParams params_;
  std::unique_ptr<PixelRayTable> rays_;
  std::unique_ptr<Relocalizer> relocalizer_;
  core::CameraIntrinsics intrinsics_{};
  std::optional<Eigen::Isometry3d> last_good_, before_last_good_;
  uint64_t lost_in_a_row_ = 0;
  // refine_prior: the last correction found, and the frames it has been carried over since; the
  // correction of the last jump, and how many frames in a row have jumped to it.
  static constexpr uint64_t kMaxCarried = 30, kConfirmJump = 3;
  std::optional<Eigen::Isometry3d> correction_, pending_;
  uint64_t carried_in_a_row_ = 0, pending_frames_ = 0;
  TrackerCounts counts_;
};

}  // namespace relume::geometry
