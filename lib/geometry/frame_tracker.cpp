#include "lib/geometry/frame_tracker.h"

#include <cmath>
#include <vector>

namespace relume::geometry {

namespace {
bool SameIntrinsics(const core::CameraIntrinsics& a, const core::CameraIntrinsics& b) {
  return a.width == b.width && a.height == b.height && a.fx == b.fx && a.fy == b.fy &&
         a.cx == b.cx && a.cy == b.cy && a.distortion == b.distortion;
}
}  // namespace

FrameTracker::FrameTracker(const EmbreeScene& scene, FrameTrackerParams params)
    : scene_(scene), params_(std::move(params)) {}

TrackResult FrameTracker::Track(const cv::Mat& depth_raw, double depth_scale,
                                const core::CameraIntrinsics& K,
                                const std::optional<Eigen::Isometry3d>& prior_in) {
  if (!rays_ || !SameIntrinsics(K, intrinsics_)) {
    intrinsics_ = K;
    rays_ = std::make_unique<PixelRayTable>(K);
    relocalizer_.reset();
  }
  const std::optional<Eigen::Isometry3d> prior =
      prior_in && prior_in->matrix().allFinite() ? prior_in : std::nullopt;
  if (params_.refine_prior) return Refine(depth_raw, depth_scale, prior);
  std::vector<Eigen::Isometry3d> guesses;
  size_t prior_guess = SIZE_MAX;  // index of the guess taken from the prior
  if (!last_good_ || (params_.reseed && prior && lost_in_a_row_ > 0)) {
    if (prior) {
      prior_guess = guesses.size();
      guesses.push_back(*prior);
    }
  } else {
    if (before_last_good_) {
      // Constant velocity: apply the last inter-frame motion once more.
      guesses.push_back(*last_good_ * (before_last_good_->inverse() * *last_good_));
    }
    guesses.push_back(*last_good_);
    if (prior && params_.prior_every) {
      prior_guess = guesses.size();
      guesses.push_back(*prior);
    }
  }
  TrackResult out;
  if (guesses.empty()) {
    ++counts_.uninitialized;
    return out;
  }
  std::optional<IcpResult> best;
  for (size_t k = 0; k < guesses.size(); ++k) {
    const Eigen::Isometry3d& g = guesses[k];
    IcpResult r = AlignDepthToMesh(scene_, *rays_, depth_raw, depth_scale, g, params_.icp);
    // A prior fixes the directions the view leaves free, so a degenerate fit from it stands.
    if (k == prior_guess && r.degenerate && r.inlier_ratio >= params_.icp.min_inlier_ratio &&
        r.rms_m <= params_.icp.max_rms_m) {
      r.ok = true;
    }
    // Before the comparison: a result that is no pose must not displace one that is.
    if (!WithinCorrection(g, r)) r.ok = false;
    const bool better =
        !best || (r.ok && !best->ok) ||
        (r.ok == best->ok &&
         (r.inlier_ratio > best->inlier_ratio + 1e-9 ||
          (std::abs(r.inlier_ratio - best->inlier_ratio) <= 1e-9 && r.rms_m < best->rms_m)));
    if (better) best = r;
  }
  if (!best->ok && params_.relocalize && last_good_ && !(params_.reseed && prior) &&
      lost_in_a_row_ % static_cast<uint64_t>(std::max(1, params_.relocalize_every)) == 0) {
    if (!relocalizer_) relocalizer_ = std::make_unique<Relocalizer>(scene_, K);
    ++counts_.searches;
    IcpResult r;
    switch (Relocalize(*relocalizer_, scene_, *rays_, depth_raw, depth_scale, params_.icp, &r)) {
      case RelocalizationOutcome::kFound:
        ++counts_.relocalized;
        best = r;
        out.relocalized = true;
        break;
      case RelocalizationOutcome::kAmbiguous:
        ++counts_.ambiguous;
        break;
      case RelocalizationOutcome::kNoFit:
        break;
    }
  }
  out.world_from_camera = best->world_from_camera;
  if (best->ok) {
    out.state = TrackState::kOk;
    before_last_good_ = last_good_;
    last_good_ = best->world_from_camera;
    lost_in_a_row_ = 0;
    ++counts_.tracked;
  } else {
    out.state = TrackState::kLost;
    // The velocity is unknown after a loss; restart from the last good pose alone.
    before_last_good_.reset();
    ++lost_in_a_row_;
    ++counts_.lost;
  }
  return out;
}

bool FrameTracker::WithinCorrection(const Eigen::Isometry3d& guess, const IcpResult& r) const {
  // ICP that ends far from its start has usually slid into an alias (a room corner looks the
  // same after a 120-degree turn): such a result is no pose.
  return Near(guess, r.world_from_camera, params_.max_correction_m, params_.max_correction_deg);
}

bool FrameTracker::Near(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b, double max_m,
                        double max_deg) {
  const Eigen::Isometry3d moved = a.inverse() * b;
  return moved.translation().norm() <= max_m &&
         Eigen::AngleAxisd(moved.rotation()).angle() <= max_deg * M_PI / 180.0;
}

TrackResult FrameTracker::Refine(const cv::Mat& depth_raw, double depth_scale,
                                 const std::optional<Eigen::Isometry3d>& prior) {
  TrackResult out;
  if (!prior) {
    ++counts_.uninitialized;
    return out;
  }
  // ICP starts from the prior as it came: from the carried correction instead, its results
  // ended less close (ATE median 0.41 against 0.26 mm on the sim's pose noise) and the sim
  // sequences read up to 0.36 dB lower with no frame refused.
  const Eigen::Isometry3d carried = correction_ ? *correction_ * *prior : *prior;
  const std::optional<Eigen::Isometry3d> fitted = FitFrom(depth_raw, depth_scale, *prior);
  std::optional<Eigen::Isometry3d> found;
  const bool within =
      fitted && Near(*prior, *fitted, params_.max_correction_m, params_.max_correction_deg);
  if (within && (!correction_ || Near(carried, *fitted, params_.max_correction_change_m,
                                      params_.max_correction_change_deg))) {
    found = fitted;
    pending_.reset();
  } else if (within) {
    // A jump: an alias or another frame's depth, unless the next frames jump the same way (the
    // prior itself jumped: a loop closure).
    const Eigen::Isometry3d c = *fitted * prior->inverse();
    if (pending_ &&
        Near(*pending_, c, params_.max_correction_change_m, params_.max_correction_change_deg)) {
      ++pending_frames_;
    } else {
      pending_frames_ = 1;
    }
    pending_ = c;
    if (pending_frames_ >= kConfirmJump) {
      found = fitted;
      pending_.reset();
    } else {
      ++counts_.jumps;
    }
  } else {
    pending_.reset();  // "in a row": a frame that fits nowhere ends a run of jumps
  }
  out.state = TrackState::kOk;
  out.refined = found.has_value();
  out.world_from_camera = found ? *found : carried;
  ++counts_.tracked;
  ++(out.refined ? counts_.refined : counts_.kept_prior);
  if (found) {
    correction_ = *found * prior->inverse();
    carried_in_a_row_ = 0;
  } else if (++carried_in_a_row_ >= kMaxCarried) {
    correction_.reset();
  }
  return out;
}

std::optional<Eigen::Isometry3d> FrameTracker::FitFrom(const cv::Mat& depth_raw, double depth_scale,
                                                       const Eigen::Isometry3d& guess) {
  IcpResult r = AlignDepthToMesh(scene_, *rays_, depth_raw, depth_scale, guess, params_.icp);
  // The prior fixes the directions the view leaves free, so a degenerate fit from it stands.
  const bool fits = r.ok || (r.degenerate && r.inlier_ratio >= params_.icp.min_inlier_ratio &&
                             r.rms_m <= params_.icp.max_rms_m);
  if (!fits) return std::nullopt;
  return r.world_from_camera;
}

}  // namespace relume::geometry
