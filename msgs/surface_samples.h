#pragma once
// SurfaceSamples: one frame's ray-cast surface samples (lib/core/surface_sample_set.h): one entry
// per considered pixel, rejected pixels kept with their flags.

#include "lib/core/surface_sample_set.h"
#include "msgs/header.h"
#include "msgs/pose_stamped.h"

namespace relume::msgs {

struct SurfaceSamples {
  static constexpr const char* kTypeName = "SurfaceSamples";
  Header header;  // frame_id: the world frame; stamp of the frame the samples came from
  // kOk, or the pose status that made the frame unusable (then the arrays are empty).
  TrackingStatus status = TrackingStatus::kOk;
  Eigen::Isometry3d world_from_camera = Eigen::Isometry3d::Identity();
  core::SurfaceSampleSet samples;
  double raycast_ms = 0;  // what making them cost, for error-against-time reports

  size_t size() const { return samples.size(); }
};

}  // namespace relume::msgs
