#pragma once
// Per-sample flag bits of a ray-cast surface sample. A sample with any kSampleReject* bit must not
// be learned from; kSampleSaturated marks a radiance that is only a lower bound.

#include <cstdint>

namespace relume::geometry {

enum SampleFlags : uint8_t {
  kSampleSaturated = 1 << 0,            // at least one channel at the top code value
  kSampleRejectDepthMismatch = 1 << 1,  // measured depth disagrees with the ray-cast depth
  kSampleRejectGrazing = 1 << 2,        // view angle beyond the grazing limit
  kSampleRejectNoHit = 1 << 3,          // the pixel ray missed the mesh
  kSampleRejectInvalid = 1 << 4,        // NaN/Inf radiance or geometry
};
inline constexpr uint8_t kSampleRejectMask =
    kSampleRejectDepthMismatch | kSampleRejectGrazing | kSampleRejectNoHit | kSampleRejectInvalid;

}  // namespace relume::geometry
