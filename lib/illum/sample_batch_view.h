#pragma once
// The learner's view of one frame of ray-cast samples: pointers into the set's arrays, no copy,
// with the camera centre and pixel footprint the set was cast with. The set must outlive the
// batch.

#include "lib/core/surface_sample_set.h"
#include "lib/illum/illumination_learner.h"

namespace relume::illum {

inline SampleBatch BatchView(const core::SurfaceSampleSet& s) {
  SampleBatch b;
  b.position_world = s.position_world.data();
  b.normal_world = s.normal_world.data();
  b.radiance = s.radiance_linear.data();
  b.flags = s.flags.data();
  b.weight = s.weight.size() == s.size() ? s.weight.data() : nullptr;
  b.count = s.size();
  b.camera_centre_world = s.camera_centre_world;
  b.focal_px = s.focal_px;
  return b;
}

}  // namespace relume::illum
