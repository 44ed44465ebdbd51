#pragma once
// StampPairer: pairs live colour and depth streams (and, optionally, poses) by stamp, as they
// arrive in any interleaving: the colour of each frame with the depth of nearest stamp within
// max_difference_ns, each depth used once, and the pose of nearest stamp within the same window.
// A colour's pairing is settled once a depth (and pose) at or after its stamp has arrived, since
// no later message can then be nearer; Flush() settles the rest at the end of a stream. For
// streams whose frames are more than 2 * max_difference apart this gives the pairs that
// AssociateStamps (lib/io/rgbd_dataset.h) gives the whole log at once.
//
// A camera's reported exposures, where the stream carries them, belong to the colour of exactly
// their stamp. Once one has come, a colour also waits for an exposure at or after its stamp, so
// that its own, sent beside it on another topic, is not missed for arriving later; a colour
// with none (a camera that reports none for it) then waits for the next frame's.

#include <cstdint>
#include <cstdlib>
#include <iterator>
#include <map>
#include <optional>

#include <Eigen/Geometry>

namespace relume::io {

template <class Color, class Depth>
class StampPairer {
 public:
  struct Frame {
    int64_t stamp_ns;  // the colour's
    Color color;
    Depth depth;
    std::optional<Eigen::Isometry3d> world_from_camera;
    double exposure_s = 0;       // the exposure of the colour's stamp; 0 = none
    int64_t depth_stamp_ns = 0;  // the depth's own, which a time offset sets apart
  };

  StampPairer(int64_t max_difference_ns, bool with_poses)
      : max_diff_(max_difference_ns), with_poses_(with_poses) {}

  void AddColor(int64_t t, Color c) { colors_.emplace(t, std::move(c)); }
  void AddDepth(int64_t t, Depth d) { depths_.emplace(t, std::move(d)); }
  // Poses are kept back to the oldest held colour's window, and at most kMaxPoses of them (a
  // pose stream that runs while no frame comes).
  static constexpr size_t kMaxPoses = 1024;
  void AddPose(int64_t t, const Eigen::Isometry3d& p) {
    poses_[t] = p;
    latest_pose_ = std::max(latest_pose_, t);
    if (poses_.size() > kMaxPoses) poses_.erase(poses_.begin());
  }
  // Held back to the oldest held colour, and at most kMaxPoses of them.
  void AddExposure(int64_t t, double exposure_s) {
    exposures_[t] = exposure_s;
    latest_exposure_ = std::max(latest_exposure_, t);
    if (exposures_.size() > kMaxPoses) exposures_.erase(exposures_.begin());
  }
  void Flush() { flushing_ = true; }

  // The oldest settled frame; nullopt while none is.
  std::optional<Frame> Next() {
    while (!colors_.empty()) {
      auto c = colors_.begin();
      const int64_t t = c->first;
      // Depths too old for this colour are too old for every later one.
      while (!depths_.empty() && depths_.begin()->first < t - max_diff_) {
        depths_.erase(depths_.begin());
        ++dropped_depth_;
      }
      auto d = Nearest(depths_, t);
      const bool depth_settled =
          flushing_ || (!depths_.empty() && std::prev(depths_.end())->first >= t);
      if (!depth_settled) return std::nullopt;
      if (d == depths_.end()) {  // nothing within the window, and nothing nearer to come
        colors_.erase(c);
        ++dropped_color_;
        continue;
      }
      const bool pose_settled = !with_poses_ || flushing_ || latest_pose_ >= t;
      if (!pose_settled) return std::nullopt;
      const bool exposure_settled =
          latest_exposure_ == INT64_MIN || flushing_ || latest_exposure_ >= t;
      if (!exposure_settled) return std::nullopt;
      Frame f{t, std::move(c->second), std::move(d->second), std::nullopt};
      f.depth_stamp_ns = d->first;
      colors_.erase(c);
      depths_.erase(d);
      TakeExposure(&f);
      if (with_poses_) {
        auto p = Nearest(poses_, t);
        if (p != poses_.end()) f.world_from_camera = p->second;
        // Poses before this frame's window serve no later frame.
        poses_.erase(poses_.begin(), poses_.lower_bound(t - max_diff_));
      }
      return f;
    }
    return std::nullopt;
  }

  // Settles the oldest colour now, with the nearest depth and pose it has (even if a nearer one
  // could still come); nullopt when it has no depth within the window (the colour is dropped),
  // or when there is no colour (the oldest depth is dropped). Bounds what a stalled stream holds.
  std::optional<Frame> SettleOldest() {
    if (colors_.empty()) {
      if (!depths_.empty()) {
        depths_.erase(depths_.begin());
        ++dropped_depth_;
      }
      return std::nullopt;
    }
    auto c = colors_.begin();
    const int64_t t = c->first;
    auto d = Nearest(depths_, t);
    if (d == depths_.end()) {
      colors_.erase(c);
      ++dropped_color_;
      return std::nullopt;
    }
    Frame f{t, std::move(c->second), std::move(d->second), std::nullopt};
    f.depth_stamp_ns = d->first;
    colors_.erase(c);
    depths_.erase(d);
    TakeExposure(&f);
    if (with_poses_) {
      auto p = Nearest(poses_, t);
      if (p != poses_.end()) f.world_from_camera = p->second;
    }
    return f;
  }

  size_t dropped_color() const { return dropped_color_; }
  size_t dropped_depth() const { return dropped_depth_; }
  size_t held() const { return colors_.size() + depths_.size(); }

 private:
  // The exposure of f's stamp, if any; those at or before it serve no later frame.
  void TakeExposure(Frame* f) {
    auto e = exposures_.find(f->stamp_ns);
    if (e != exposures_.end()) f->exposure_s = e->second;
    exposures_.erase(exposures_.begin(), exposures_.upper_bound(f->stamp_ns));
  }

  template <class M>
  typename M::iterator Nearest(M& m, int64_t t) {
    auto best = m.end();
    for (auto it = m.lower_bound(t - max_diff_); it != m.end() && it->first <= t + max_diff_;
         ++it) {
      if (best == m.end() || std::llabs(it->first - t) < std::llabs(best->first - t)) best = it;
    }
    return best;
  }

  int64_t max_diff_;
  bool with_poses_;
  bool flushing_ = false;
  std::multimap<int64_t, Color> colors_;
  std::multimap<int64_t, Depth> depths_;
  std::map<int64_t, Eigen::Isometry3d> poses_;
  int64_t latest_pose_ = INT64_MIN;
  std::map<int64_t, double> exposures_;
  int64_t latest_exposure_ = INT64_MIN;
  size_t dropped_color_ = 0, dropped_depth_ = 0;
};

}  // namespace relume::io
