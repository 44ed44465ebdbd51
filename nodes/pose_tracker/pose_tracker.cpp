#include "nodes/pose_tracker/pose_tracker.h"

#include <cstdlib>
#include <iostream>

#include "lib/geometry/mesh_io.h"
#include "lib/geometry/motion.h"
#include "lib/graph/node_registry.h"

namespace relume::nodes {
namespace {
const PoseTrackerNodeParams kDefaults;
}  // namespace

PoseTracker::PoseTracker(const graph::NodeConfig& config)
    : Node(config),
      mode_(DeclareParam("mode", kDefaults.mode, "", "'passthrough' or 'mesh_icp'")),
      mesh_path_(DeclareParam("mesh", kDefaults.mesh, "", "room mesh (mesh_icp)")),
      prior_mode_(
          DeclareParam("prior", kDefaults.prior, "", "'first', 'every', 'refine' or 'none'")),
      pose_out_(DeclareOutput<msgs::PoseStamped>("pose", "camera pose per frame")) {
  const auto init = DeclareParam<std::vector<double>>(
      "initial_pose", {}, "m, quaternion", "[tx, ty, tz, qx, qy, qz, qw] when prior = none");
  params_.icp.min_inlier_ratio = DeclareParam<double>(
      "min_inlier_ratio", params_.icp.min_inlier_ratio, "", "loss test: smallest inlier fraction");
  params_.icp.max_rms_m =
      DeclareParam<double>("max_rms_m", params_.icp.max_rms_m, "m", "loss test: largest RMS");
  params_.icp.min_conditioning = DeclareParam<double>(
      "min_conditioning", params_.icp.min_conditioning, "",
      "loss test: smallest eigenvalue ratio; below it the view cannot fix the pose");
  params_.max_correction_m = DeclareParam("max_correction_m", params_.max_correction_m, "m",
                                          "loss test: largest move away from the starting guess");
  params_.max_correction_deg = DeclareParam("max_correction_deg", params_.max_correction_deg, "deg",
                                            "loss test: largest turn away from the starting guess");
  params_.max_correction_change_m =
      DeclareParam("max_correction_change_m", params_.max_correction_change_m, "m",
                   "refine: largest change of the correction from one frame to the next");
  params_.max_correction_change_deg =
      DeclareParam("max_correction_change_deg", params_.max_correction_change_deg, "deg",
                   "refine: largest change of the correction's turn from one frame to the next");
  params_.reseed =
      DeclareParam("reseed_from_prior", params_.reseed, "",
                   "after a loss, restart from the prior stream (an external relocaliser)");
  params_.relocalize = DeclareParam("relocalize", params_.relocalize, "",
                                    "after a loss, search the whole room for the pose");
  params_.relocalize_every = DeclareParam("relocalize_every", params_.relocalize_every, "frames",
                                          "lost frames between two searches");
  if (params_.relocalize_every < 1) ThrowParamError("relocalize_every", "must be >= 1");
  params_.prior_every = prior_mode_ == "every";
  params_.refine_prior = prior_mode_ == "refine";
  if (mode_ != "passthrough" && mode_ != "mesh_icp") {
    ThrowParamError("mode", "must be 'passthrough' or 'mesh_icp', got '" + mode_ + "'");
  }
  if (prior_mode_ != "first" && prior_mode_ != "every" && prior_mode_ != "refine" &&
      prior_mode_ != "none") {
    ThrowParamError("prior",
                    "must be 'first', 'every', 'refine' or 'none', got '" + prior_mode_ + "'");
  }
  if (!init.empty()) {
    if (init.size() != 7) ThrowParamError("initial_pose", "needs 7 numbers: tx ty tz qx qy qz qw");
    Eigen::Quaterniond q(init[6], init[3], init[4], init[5]);
    if (std::abs(q.norm() - 1) > 1e-3)
      ThrowParamError("initial_pose", "quaternion is not unit length");
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = q.normalized().toRotationMatrix();
    T.translation() = Eigen::Vector3d(init[0], init[1], init[2]);
    initial_pose_ = T;
  }
  if (!(params_.icp.min_inlier_ratio >= 0 && params_.icp.min_inlier_ratio <= 1)) {
    ThrowParamError("min_inlier_ratio", "must be in [0, 1]");
  }
  if (!(params_.icp.max_rms_m > 0)) ThrowParamError("max_rms_m", "must be > 0");
  if (!(params_.icp.min_conditioning >= 0)) ThrowParamError("min_conditioning", "must be >= 0");
  if (!(params_.max_correction_m > 0)) ThrowParamError("max_correction_m", "must be > 0");
  if (!(params_.max_correction_deg > 0)) ThrowParamError("max_correction_deg", "must be > 0");
  if (!(params_.max_correction_change_m > 0)) {
    ThrowParamError("max_correction_change_m", "must be > 0");
  }
  if (!(params_.max_correction_change_deg > 0)) {
    ThrowParamError("max_correction_change_deg", "must be > 0");
  }

  if (mode_ == "passthrough") {
    DeclareInput<msgs::PoseStamped>(
        "prior", [this](const auto& p) { pose_out_.Publish(p); }, "poses to forward");
    DeclareForwarding("prior", "pose");
    return;
  }
  if (mesh_path_.empty() && !config.describe_only) ThrowParamError("mesh", "mesh_icp needs a mesh");
  if (prior_mode_ == "none" && !initial_pose_ && !config.describe_only) {
    ThrowParamError("initial_pose", "prior = none needs an initial_pose");
  }
  DeclareInput<msgs::RgbdFrame>(
      "frame",
      [this](const auto& f) {
        if (prior_mode_ == "none") {
          Track(f, nullptr);
        } else if (auto p = pairer_.AddA(f)) {
          Track(p->first, p->second.get());
        }
      },
      "depth frames to track");
  if (prior_mode_ != "none") {
    DeclareInput<msgs::PoseStamped>(
        "prior",
        [this](const auto& pose) {
          if (auto p = pairer_.AddB(pose)) Track(p->first, p->second.get());
        },
        "prior poses (the first seeds the tracker)");
  }
}

void PoseTracker::Start() {
  if (mode_ != "mesh_icp") return;
  scene_ = geometry::LoadMeshScene(mesh_path_);
  tracker_ = std::make_unique<geometry::FrameTracker>(*scene_, params_);
}

void PoseTracker::Track(const std::shared_ptr<const msgs::RgbdFrame>& frame,
                        const msgs::PoseStamped* prior) {
  msgs::PoseStamped out;
  out.header = {frame->header.stamp_ns, frame->header.seq, "world"};
  if (!frame->calibration) throw std::runtime_error("frame without calibration");
  std::optional<Eigen::Isometry3d> guess;
  if (prior && prior->status == msgs::TrackingStatus::kOk) {
    guess = prior->world_from_camera;
  } else if (initial_pose_ && tracker_->counts().tracked + tracker_->counts().lost == 0) {
    guess = initial_pose_;
  }
  // ICP finds the camera where it took the depth. Taken apart from the colour, the depth is
  // sought from the guess moved along the camera's motion to the depth's instant, and the pose
  // published is the result moved back to the colour's.
  // Refining, the camera's motion is the given poses' own (ICP's results would carry one
  // frame's mistake into the next); tracking, it is what ICP found.
  if (params_.refine_prior) {
    if (prior && prior->status == msgs::TrackingStatus::kOk) {
      prior_history_.Push(prior->header.stamp_ns, prior->world_from_camera);
    } else {
      prior_history_.Reset();
    }
  }
  const std::optional<Eigen::Isometry3d> color_from_depth_time =
      MotionToDepthTime(*frame, params_.refine_prior ? prior_history_ : icp_history_);
  if (guess && color_from_depth_time) guess = *guess * *color_from_depth_time;
  const cv::Mat& depth = registrar_.InColor(frame->depth_raw, *frame->calibration);
  const geometry::TrackResult r = tracker_->Track(depth, frame->calibration->depth_scale,
                                                  frame->calibration->intrinsics, guess);
  out.world_from_camera = r.world_from_camera;
  if (r.state == geometry::TrackState::kOk && color_from_depth_time) {
    out.world_from_camera = r.world_from_camera * color_from_depth_time->inverse();
    ++delay_corrected_;
  }
  if (r.state == geometry::TrackState::kOk) {
    icp_history_.Push(frame->depth_stamp_ns.value_or(frame->header.stamp_ns), r.world_from_camera);
  } else {
    icp_history_.Reset();
  }
  switch (r.state) {
    case geometry::TrackState::kOk:
      out.status = msgs::TrackingStatus::kOk;
      break;
    case geometry::TrackState::kLost:
      out.status = msgs::TrackingStatus::kLost;
      break;
    case geometry::TrackState::kUninitialized:
      out.status = msgs::TrackingStatus::kUninitialized;
      break;
  }
  pose_out_.Publish(std::move(out));
}

std::optional<Eigen::Isometry3d> PoseTracker::MotionToDepthTime(const msgs::RgbdFrame& frame,
                                                                const PoseHistory& history) {
  if (!frame.depth_stamp_ns || *frame.depth_stamp_ns == frame.header.stamp_ns) return std::nullopt;
  ++delayed_;
  // Constant velocity over the history's last two poses; none across a loss, a long gap or from
  // long ago.
  constexpr int64_t kLongestNs = 500'000'000;
  const int64_t delay_ns = *frame.depth_stamp_ns - frame.header.stamp_ns;
  if (!history.last || !history.before || std::llabs(delay_ns) > kLongestNs) return std::nullopt;
  const int64_t step_ns = history.last->first - history.before->first;
  if (step_ns <= 0 || step_ns > kLongestNs ||
      frame.header.stamp_ns - history.last->first > kLongestNs) {
    return std::nullopt;
  }
  const double f = static_cast<double>(delay_ns) / step_ns;
  return geometry::ScaleMotion(history.before->second.inverse() * history.last->second, f);
}

void PoseTracker::OnEndOfStream() {
  if (mode_ != "mesh_icp" || !tracker_) return;
  const geometry::TrackerCounts& c = tracker_->counts();
  std::cerr << "relume: " << Context() << ": tracked " << c.tracked << ", lost " << c.lost
            << ", uninitialized " << c.uninitialized << " frames";
  if (params_.refine_prior) {
    std::cerr << "; refined " << c.refined << ", kept " << c.kept_prior
              << " priors the depth could not fix (" << c.jumps
              << " of them whose ICP moved beyond max_correction_change)";
  }
  if (delayed_ > 0) {
    std::cerr << "; " << delayed_ << " frames' depth taken apart from their colour, "
              << delay_corrected_ << " of them moved to the colour's instant";
  }
  if (params_.relocalize) {
    std::cerr << "; relocalized " << c.relocalized << " of " << c.searches << " searches ("
              << c.ambiguous << " ambiguous)";
  }
  std::cerr << "\n";
}

}  // namespace relume::nodes

RELUME_REGISTER_NODE(relume::nodes::PoseTracker, "pose_tracker",
                     "Camera poses: passthrough from the log, or frame-to-mesh ICP")
