#pragma once
// Per-sample flag bits of a ray-cast surface sample, and a frame's count of each outcome. A sample
// with any kSampleReject* bit must not be learned from; kSampleSaturated marks a radiance that is
// only a lower bound.

#include <cstdint>

namespace relume::core {

enum SampleFlags : uint8_t {
  kSampleSaturated = 1 << 0,             // at least one channel at the top code value
  kSampleRejectDepthMismatch = 1 << 1,   // measured depth disagrees with the ray-cast depth
  kSampleRejectGrazing = 1 << 2,         // view angle beyond the grazing limit
  kSampleRejectNoHit = 1 << 3,           // the pixel ray missed the mesh
  kSampleRejectInvalid = 1 << 4,         // NaN/Inf radiance or geometry
  kSampleRejectDepthEdge = 1 << 5,       // near a jump in the measured depth (misregistration)
  kSampleRejectSaturationEdge = 1 << 6,  // saturated beside a far darker pixel: a source's blur
};
inline constexpr uint8_t kSampleRejectMask = kSampleRejectDepthMismatch | kSampleRejectGrazing |
                                             kSampleRejectNoHit | kSampleRejectInvalid |
                                             kSampleRejectDepthEdge | kSampleRejectSaturationEdge;

struct SampleCounts {
  uint32_t pixels = 0;     // pixels considered (ROI at stride)
  uint32_t used = 0;       // no rejection flag
  uint32_t saturated = 0;  // used, but a channel saturated (flag only)
  uint32_t no_hit = 0;
  uint32_t depth_mismatch = 0;
  uint32_t grazing = 0;
  uint32_t invalid = 0;   // non-finite radiance or geometry
  uint32_t no_depth = 0;  // used without a depth check: the sensor had no reading
  uint32_t depth_edge = 0;
  uint32_t saturation_edge = 0;

  SampleCounts& operator+=(const SampleCounts& o) {
    pixels += o.pixels;
    used += o.used;
    saturated += o.saturated;
    no_hit += o.no_hit;
    depth_mismatch += o.depth_mismatch;
    grazing += o.grazing;
    invalid += o.invalid;
    no_depth += o.no_depth;
    depth_edge += o.depth_edge;
    saturation_edge += o.saturation_edge;
    return *this;
  }
};

}  // namespace relume::core
