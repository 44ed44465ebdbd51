#include "nodes/pose_tracker/pose_tracker.h"

#include <iostream>

#include "lib/geometry/mesh_io.h"
#include "lib/graph/node_registry.h"

namespace relume::nodes {

PoseTracker::PoseTracker(const graph::NodeConfig& config)
    : Node(config),
      mode_(DeclareParam<std::string>("mode", "passthrough", "", "'passthrough' or 'mesh_icp'")),
      mesh_path_(DeclareParam<std::string>("mesh", "", "", "room mesh (mesh_icp)")),
      prior_mode_(DeclareParam<std::string>("prior", "first", "", "'first', 'every' or 'none'")),
      pose_out_(DeclareOutput<msgs::PoseStamped>("pose", "camera pose per frame")) {
  const auto init = DeclareParam<std::vector<double>>(
      "initial_pose", {}, "m, quaternion", "[tx, ty, tz, qx, qy, qz, qw] when prior = none");
  icp_.min_inlier_ratio = DeclareParam<double>("min_inlier_ratio", icp_.min_inlier_ratio, "",
                                               "loss test: smallest inlier fraction");
  icp_.max_rms_m = DeclareParam<double>("max_rms_m", icp_.max_rms_m, "m", "loss test: largest RMS");
  icp_.min_conditioning = DeclareParam<double>(
      "min_conditioning", icp_.min_conditioning, "",
      "loss test: smallest eigenvalue ratio; below it the view cannot fix the pose");
  max_correction_m_ = DeclareParam<double>("max_correction_m", 0.5, "m",
                                           "loss test: largest move away from the starting guess");
  max_correction_deg_ = DeclareParam<double>(
      "max_correction_deg", 30.0, "deg", "loss test: largest turn away from the starting guess");
  reseed_ =
      DeclareParam<bool>("reseed_from_prior", false, "",
                         "after a loss, restart from the prior stream (an external relocaliser)");
  relocalize_ = DeclareParam<bool>("relocalize", false, "",
                                   "after a loss, search the whole room for the pose");
  relocalize_every_ =
      DeclareParam<int>("relocalize_every", 5, "frames", "lost frames between two searches");
  if (relocalize_every_ < 1) ThrowParamError("relocalize_every", "must be >= 1");
  if (mode_ != "passthrough" && mode_ != "mesh_icp") {
    ThrowParamError("mode", "must be 'passthrough' or 'mesh_icp', got '" + mode_ + "'");
  }
  if (prior_mode_ != "first" && prior_mode_ != "every" && prior_mode_ != "none") {
    ThrowParamError("prior", "must be 'first', 'every' or 'none', got '" + prior_mode_ + "'");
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
  if (!(icp_.min_inlier_ratio >= 0 && icp_.min_inlier_ratio <= 1)) {
    ThrowParamError("min_inlier_ratio", "must be in [0, 1]");
  }
  if (!(icp_.max_rms_m > 0)) ThrowParamError("max_rms_m", "must be > 0");
  if (!(icp_.min_conditioning >= 0)) ThrowParamError("min_conditioning", "must be >= 0");
  if (!(max_correction_m_ > 0)) ThrowParamError("max_correction_m", "must be > 0");
  if (!(max_correction_deg_ > 0)) ThrowParamError("max_correction_deg", "must be > 0");

  if (mode_ == "passthrough") {
    DeclareInput<msgs::PoseStamped>(
        "prior", [this](const auto& p) { pose_out_.Publish(p); }, "poses to forward");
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
}

void PoseTracker::Track(const std::shared_ptr<const msgs::RgbdFrame>& frame,
                        const msgs::PoseStamped* prior) {
  msgs::PoseStamped out;
  out.header = {frame->header.stamp_ns, frame->header.seq, "world"};
  if (frame->depth_raw.empty())
    throw std::runtime_error("mesh_icp needs depth; the frame has none");
  if (frame->calibration.get() != calibration_) {
    calibration_ = frame->calibration.get();
    rays_ = std::make_unique<geometry::PixelRayTable>(calibration_->intrinsics);
  }
  const bool prior_ok = prior && prior->status == msgs::TrackingStatus::kOk &&
                        prior->world_from_camera.matrix().allFinite();
  std::vector<Eigen::Isometry3d> guesses;
  size_t prior_guess = SIZE_MAX;  // index of the guess taken from the prior stream
  if (!last_good_ || (reseed_ && prior_ok && lost_in_a_row_ > 0)) {
    if (prior_ok) {
      prior_guess = guesses.size();
      guesses.push_back(prior->world_from_camera);
    } else if (initial_pose_ && tracked_ + lost_ == 0) {
      guesses.push_back(*initial_pose_);
    }
  } else {
    if (before_last_good_) {
      // Constant velocity: apply the last inter-frame motion once more.
      guesses.push_back(*last_good_ * (before_last_good_->inverse() * *last_good_));
    }
    guesses.push_back(*last_good_);
    if (prior_ok && prior_mode_ == "every") {
      prior_guess = guesses.size();
      guesses.push_back(prior->world_from_camera);
    }
  }
  if (guesses.empty()) {
    out.status = msgs::TrackingStatus::kUninitialized;
    ++uninitialized_;
    pose_out_.Publish(std::move(out));
    return;
  }
  std::optional<geometry::IcpResult> best;
  for (size_t k = 0; k < guesses.size(); ++k) {
    const Eigen::Isometry3d& g = guesses[k];
    geometry::IcpResult r = geometry::AlignDepthToMesh(*scene_, *rays_, frame->depth_raw,
                                                       calibration_->depth_scale, g, icp_);
    // A prior fixes the directions the view leaves free, so a degenerate fit from it stands.
    if (k == prior_guess && r.degenerate && r.inlier_ratio >= icp_.min_inlier_ratio &&
        r.rms_m <= icp_.max_rms_m) {
      r.ok = true;
    }
    const bool better =
        !best || (r.ok && !best->ok) ||
        (r.ok == best->ok &&
         (r.inlier_ratio > best->inlier_ratio + 1e-9 ||
          (std::abs(r.inlier_ratio - best->inlier_ratio) <= 1e-9 && r.rms_m < best->rms_m)));
    // ICP that ends far from its start has usually slid into an alias (a room corner looks the
    // same after a 120-degree turn): such a result is no pose.
    const Eigen::Isometry3d moved = g.inverse() * r.world_from_camera;
    if (moved.translation().norm() > max_correction_m_ ||
        Eigen::AngleAxisd(moved.rotation()).angle() > max_correction_deg_ * M_PI / 180.0) {
      r.ok = false;
    }
    if (better) best = r;
  }
  if (!best->ok && relocalize_ && last_good_ && !(reseed_ && prior_ok) &&
      lost_in_a_row_ % relocalize_every_ == 0) {
    if (auto r = Relocalize(*frame)) best = r;
  }
  out.world_from_camera = best->world_from_camera;
  if (best->ok) {
    out.status = msgs::TrackingStatus::kOk;
    before_last_good_ = last_good_;
    last_good_ = best->world_from_camera;
    lost_in_a_row_ = 0;
    ++tracked_;
  } else {
    out.status = msgs::TrackingStatus::kLost;
    // The velocity is unknown after a loss; restart from the last good pose alone.
    before_last_good_.reset();
    ++lost_in_a_row_;
    ++lost_;
  }
  pose_out_.Publish(std::move(out));
}

std::optional<geometry::IcpResult> PoseTracker::Relocalize(const msgs::RgbdFrame& frame) {
  if (!relocalizer_) {
    relocalizer_ = std::make_unique<geometry::Relocalizer>(*scene_, calibration_->intrinsics);
  }
  ++relocalize_tries_;
  const auto candidates = relocalizer_->Search(frame.depth_raw, calibration_->depth_scale);
  std::vector<geometry::IcpResult> ok;
  for (const auto& c : candidates) {
    geometry::IcpResult r = geometry::AlignDepthToMesh(
        *scene_, *rays_, frame.depth_raw, calibration_->depth_scale, c.world_from_camera, icp_);
    if (r.ok && !r.degenerate) ok.push_back(r);
  }
  if (ok.empty()) return std::nullopt;
  std::sort(ok.begin(), ok.end(), [](const auto& a, const auto& b) {
    return a.inlier_ratio > b.inlier_ratio ||
           (a.inlier_ratio == b.inlier_ratio && a.rms_m < b.rms_m);
  });
  // A second pose, elsewhere, that fits nearly as well: the view is ambiguous; stay lost.
  for (size_t k = 1; k < ok.size(); ++k) {
    const Eigen::Isometry3d d = ok[0].world_from_camera.inverse() * ok[k].world_from_camera;
    const bool distinct = d.translation().norm() > 0.3 ||
                          Eigen::AngleAxisd(d.rotation()).angle() > 20.0 * M_PI / 180.0;
    if (distinct && ok[k].inlier_ratio > ok[0].inlier_ratio - 0.03) {
      ++ambiguous_;
      return std::nullopt;
    }
  }
  ++relocalized_;
  return ok[0];
}

void PoseTracker::OnEndOfStream() {
  if (mode_ != "mesh_icp") return;
  std::cerr << "relume: " << Context() << ": tracked " << tracked_ << ", lost " << lost_
            << ", uninitialized " << uninitialized_ << " frames";
  if (relocalize_) {
    std::cerr << "; relocalized " << relocalized_ << " of " << relocalize_tries_ << " searches ("
              << ambiguous_ << " ambiguous)";
  }
  std::cerr << "\n";
}

}  // namespace relume::nodes

RELUME_REGISTER_NODE(relume::nodes::PoseTracker, "pose_tracker",
                     "Camera poses: passthrough from the log, or frame-to-mesh ICP")
