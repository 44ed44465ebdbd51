#pragma once
// SurfaceSamples: one ray-cast surface sample per considered pixel of a frame (method.md
// section 1). Structure of arrays: index i of every vector describes the same pixel. Rejected
// pixels stay in the arrays with their flags, so that per-pixel outputs (live feedback) can be
// laid out without a second index.

#include <cstdint>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "lib/geometry/sample_flags.h"
#include "lib/geometry/surface_sampler.h"
#include "msgs/header.h"
#include "msgs/pose_stamped.h"

namespace relume::msgs {

using geometry::kSampleRejectDepthMismatch;
using geometry::kSampleRejectGrazing;
using geometry::kSampleRejectInvalid;
using geometry::kSampleRejectMask;
using geometry::kSampleRejectNoHit;
using geometry::kSampleSaturated;
using geometry::SampleCounts;

struct SurfaceSamples {
  static constexpr const char* kTypeName = "SurfaceSamples";
  Header header;  // frame_id: the world frame; stamp of the frame the samples came from
  // kOk, or the pose status that made the frame unusable (then the arrays are empty).
  TrackingStatus status = TrackingStatus::kOk;
  int image_width = 0;
  int image_height = 0;
  double focal_px = 0;  // mean focal length, for pixel footprints
  Eigen::Isometry3d world_from_camera = Eigen::Isometry3d::Identity();
  std::vector<Eigen::Vector3f> position_world;
  std::vector<Eigen::Vector3f> normal_world;     // unit, facing the camera
  std::vector<Eigen::Vector3f> radiance_linear;  // RGB, camera units after exposure
  std::vector<uint32_t> pixel_index;             // y * image_width + x
  std::vector<uint8_t> flags;                    // geometry::SampleFlags bits
  SampleCounts counts;

  size_t size() const { return pixel_index.size(); }
};

}  // namespace relume::msgs
