#include "lib/render/sim_trajectory.h"

#include <algorithm>
#include <cmath>

namespace relume::render {
namespace {

Eigen::Isometry3d LookAlong(const Eigen::Vector3d& p, const Eigen::Vector3d& forward) {
  const Eigen::Vector3d z = forward.normalized();
  const Eigen::Vector3d x = z.cross(Eigen::Vector3d::UnitZ()).normalized();
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear().col(0) = x;
  T.linear().col(1) = z.cross(x);
  T.linear().col(2) = z;
  T.translation() = p;
  return T;
}

// Where frame i of the phase [begin, end) is along it: i + a sin(2 pi c (i - begin) / n), whose
// rate is 1 + swing cos(...), with c whole swings over the phase's n frames.
double Paced(double i, double begin, double end, double swing, double period) {
  const double n = end - begin;
  if (swing == 0 || !(n > 0)) return i;
  const double cycles = std::max(1.0, std::round(n / period));
  return i + swing * n / (2 * M_PI * cycles) * std::sin(2 * M_PI * cycles * (i - begin) / n);
}

}  // namespace

Eigen::Isometry3d SimTrajectory::PoseAt(double frame) const {
  const double learn = static_cast<double>(learn_frames);
  const double i = frame < learn
                       ? Paced(frame, 0, learn, pace_swing, pace_period_frames)
                       : Paced(frame, learn, static_cast<double>(std::max(frames, learn_frames)),
                               pace_swing, pace_period_frames);
  if (i < static_cast<double>(learn_frames)) {
    // Outwards, pitching up and down round the circle; the last third looks steeply up at the
    // ceiling over the middle of the room.
    const double s = i / static_cast<double>(std::max<int64_t>(1, learn_frames));
    const double a = 2 * M_PI * s;
    const bool up = s >= 2.0 / 3.0;
    const double pitch = up ? 0.9 : 0.45 * std::sin(6 * M_PI * s);
    const double yaw = up ? a + M_PI - 0.4 : a + 0.6;
    const Eigen::Vector3d p(orbit_radius_m * std::cos(a), orbit_radius_m * std::sin(a), height_m);
    const Eigen::Vector3d fwd(std::cos(pitch) * std::cos(yaw), std::cos(pitch) * std::sin(yaw),
                              std::sin(pitch));
    return LookAlong(p, fwd);
  }
  const int64_t n = std::max<int64_t>(1, frames - learn_frames);
  const double s = (i - static_cast<double>(learn_frames)) / static_cast<double>(n);
  const double a = 2 * M_PI * s + 0.3;
  const Eigen::Vector3d p(inner_radius_m * std::cos(a), inner_radius_m * std::sin(a),
                          height_m - 0.1 * std::sin(4 * M_PI * s));
  return LookAlong(p, target_m - p);
}

}  // namespace relume::render
