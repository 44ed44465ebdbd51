#include "lib/geometry/motion.h"

#include <cmath>

namespace relume::geometry {

Eigen::Isometry3d ScaleMotion(const Eigen::Isometry3d& motion, double f) {
  Eigen::Isometry3d out = Eigen::Isometry3d::Identity();
  if (!std::isfinite(f) || !motion.matrix().allFinite()) return out;
  const Eigen::AngleAxisd turn(motion.linear());
  out.linear() = Eigen::AngleAxisd(f * turn.angle(), turn.axis()).toRotationMatrix();
  out.translation() = f * motion.translation();
  return out;
}

}  // namespace relume::geometry
