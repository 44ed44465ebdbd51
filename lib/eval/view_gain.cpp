#include "lib/eval/view_gain.h"

#include <algorithm>
#include <cmath>
#include <utility>

namespace relume::eval {

namespace {

// The share of content two views do not share, about (view_gain.h).
double ContentDistance(const LearnedFrameGain& f, const Eigen::Isometry3d& view) {
  const Eigen::Vector3d a = f.world_from_camera.linear().col(2), b = view.linear().col(2);
  const double angle = std::atan2(a.cross(b).norm(), a.dot(b));
  return angle + (f.world_from_camera.translation() - view.translation()).norm() / f.mean_depth_m;
}

ViewGain FromNearestViews(const std::vector<LearnedFrameGain>& usable,
                          const Eigen::Isometry3d& view, const ViewGainParams& p) {
  std::vector<std::pair<double, size_t>> by_distance;
  for (size_t i = 0; i < usable.size(); ++i) {
    const LearnedFrameGain& f = usable[i];
    if (!(f.mean_depth_m > 0) || !std::isfinite(f.mean_depth_m) ||
        !f.world_from_camera.matrix().allFinite()) {
      continue;
    }
    const double d = ContentDistance(f, view);
    if (std::isfinite(d)) by_distance.push_back({d, i});
  }
  ViewGain out;
  if (by_distance.empty()) return out;
  const size_t k = std::min(by_distance.size(), static_cast<size_t>(std::max(1, p.nearest)));
  std::partial_sort(by_distance.begin(), by_distance.begin() + k, by_distance.end());
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  double weights = 0;
  for (size_t j = 0; j < k; ++j) {
    const double w = 1 / (by_distance[j].first + p.distance_floor);
    sum += w * usable[by_distance[j].second].gain_rgb;
    weights += w;
  }
  out.gain_rgb = sum / weights;
  out.source = ViewGainSource::kNearestViews;
  return out;
}

}  // namespace

ViewGain PredictViewGain(const std::vector<LearnedFrameGain>& frames,
                         std::optional<int64_t> view_stamp_ns,
                         const Eigen::Isometry3d& view_world_from_camera, const ViewGainParams& p) {
  std::vector<LearnedFrameGain> usable;
  usable.reserve(frames.size());
  for (const LearnedFrameGain& f : frames) {
    if (f.gain_rgb.allFinite() && (f.gain_rgb.array() > 0).all()) usable.push_back(f);
  }
  ViewGain out;
  if (usable.empty()) return out;
  if (!view_stamp_ns) {
    if (view_world_from_camera.matrix().allFinite()) {
      out = FromNearestViews(usable, view_world_from_camera, p);
      if (out.source != ViewGainSource::kNone) return out;
    }
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    for (const LearnedFrameGain& f : usable) sum += f.gain_rgb;
    out.gain_rgb = sum / static_cast<double>(usable.size());
    out.source = ViewGainSource::kMean;
    return out;
  }
  // A log's stamps need not rise in the order its frames were learned (a bag merged from
  // several recordings, a replay that pairs late): the search below needs them sorted.
  std::stable_sort(
      usable.begin(), usable.end(),
      [](const LearnedFrameGain& a, const LearnedFrameGain& b) { return a.stamp_ns < b.stamp_ns; });
  const int64_t t = *view_stamp_ns;
  const auto after =
      std::lower_bound(usable.begin(), usable.end(), t,
                       [](const LearnedFrameGain& f, int64_t stamp) { return f.stamp_ns < stamp; });
  out.source = ViewGainSource::kStamp;
  if (after == usable.begin()) {
    out.gain_rgb = after->gain_rgb;
  } else if (after == usable.end()) {
    out.gain_rgb = usable.back().gain_rgb;
  } else {
    const LearnedFrameGain& a = *(after - 1);
    const LearnedFrameGain& b = *after;
    const double w =
        static_cast<double>(t - a.stamp_ns) / static_cast<double>(b.stamp_ns - a.stamp_ns);
    out.gain_rgb = (1 - w) * a.gain_rgb + w * b.gain_rgb;
  }
  return out;
}

const char* ToString(ViewGainSource s) {
  switch (s) {
    case ViewGainSource::kStamp:
      return "stamp";
    case ViewGainSource::kNearestViews:
      return "nearest_views";
    case ViewGainSource::kMean:
      return "mean";
    case ViewGainSource::kNone:
      break;
  }
  return "none";
}

}  // namespace relume::eval
