#pragma once
// SurfaceSamples: one ray-cast surface sample per used pixel of a frame (method.md section 1).
// Structure of arrays: index i of every vector describes the same pixel.

#include <cstdint>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "msgs/header.h"

namespace relume::msgs {

// Bit flags per sample. A sample with any kReject* bit must not be learned from.
enum SampleFlags : uint8_t {
  kSampleSaturated = 1 << 0,            // at least one channel at the top code value
  kSampleRejectDepthMismatch = 1 << 1,  // measured depth disagrees with the ray-cast depth
  kSampleRejectGrazing = 1 << 2,        // view angle beyond the grazing limit
  kSampleRejectNoHit = 1 << 3,          // the pixel ray missed the mesh
  kSampleRejectInvalid = 1 << 4,        // NaN/Inf radiance or geometry
};
inline constexpr uint8_t kSampleRejectMask = kSampleRejectDepthMismatch | kSampleRejectGrazing |
                                             kSampleRejectNoHit | kSampleRejectInvalid;

struct SurfaceSamples {
  static constexpr const char* kTypeName = "SurfaceSamples";
  Header header;  // frame_id: the world frame
  int image_width = 0;
  int image_height = 0;
  Eigen::Isometry3d world_from_camera = Eigen::Isometry3d::Identity();
  std::vector<Eigen::Vector3f> position_world;
  std::vector<Eigen::Vector3f> normal_world;     // unit, facing the camera
  std::vector<Eigen::Vector3f> radiance_linear;  // RGB, camera units after exposure
  std::vector<uint32_t> pixel_index;             // y * image_width + x
  std::vector<uint8_t> flags;                    // SampleFlags

  size_t size() const { return pixel_index.size(); }
};

}  // namespace relume::msgs
