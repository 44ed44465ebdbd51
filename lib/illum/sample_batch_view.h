#pragma once
// The learner's view of one frame of ray-cast samples: pointers into the sampler's arrays, no
// copy. The set must outlive the batch.

#include <Eigen/Core>

#include "lib/geometry/surface_sampler.h"
#include "lib/illum/illumination_learner.h"

namespace relume::illum {

inline SampleBatch BatchView(const geometry::SurfaceSampleSet& s,
                             const Eigen::Vector3d& camera_centre_world, double focal_px) {
  SampleBatch b;
  b.position_world = s.position_world.data();
  b.normal_world = s.normal_world.data();
  b.radiance = s.radiance_linear.data();
  b.flags = s.flags.data();
  b.count = s.size();
  b.camera_centre_world = camera_centre_world;
  b.focal_px = focal_px;
  return b;
}

}  // namespace relume::illum
