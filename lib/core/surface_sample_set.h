#pragma once
// SurfaceSampleSet: one frame's ray-cast surface samples (method.md section 1), one entry per
// considered pixel, structure of arrays: index i of every vector describes the same pixel.
// Rejected pixels keep their entry and their flags, so that per-pixel outputs (live feedback)
// can be laid out without a second index. It also says where the camera was and how large a
// pixel is, which is all a learner needs to size a new model.

#include <cmath>
#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "lib/core/sample_flags.h"

namespace relume::core {

struct SurfaceSampleSet {
  int image_width = 0;
  int image_height = 0;
  // Mean focal length, for pixel footprints: a pixel at distance d spans d / focal_px metres.
  double focal_px = 0;
  Eigen::Vector3d camera_centre_world = Eigen::Vector3d::Zero();
  // Linear radiance of the top camera code: a measurement near it is only a lower bound.
  float saturation_linear = 1.0f;
  // The frame's exposure is known (the calibration fixes it), so no photometric gain is fitted.
  bool exposure_fixed = false;
  // The exposure the camera reported for this frame over the reference exposure its radiance
  // was scaled to (geometry::FrameSampler); 1 where none was reported.
  double exposure_relative = 1;
  std::vector<Eigen::Vector3f> position_world;
  std::vector<Eigen::Vector3f> normal_world;     // unit, facing the camera
  std::vector<Eigen::Vector3f> radiance_linear;  // RGB, camera units after exposure
  std::vector<uint32_t> pixel_index;             // y * image_width + x
  std::vector<uint8_t> flags;                    // SampleFlags bits
  // How much each sample counts in learning, in (0, 1]: empty when all count fully (see
  // geometry::SurfaceSamplerParams::grazing_weight_deg).
  std::vector<float> weight;
  SampleCounts counts;

  size_t size() const { return pixel_index.size(); }
};

// The mean distance from the camera to the samples not rejected, over every stride-th entry (a
// frame's depth, to compare views by); 0 where none has a finite position.
inline double MeanSampleDistanceM(const SurfaceSampleSet& s, size_t stride = 64) {
  double sum = 0;
  size_t n = 0;
  for (size_t i = 0; i < s.size(); i += stride) {
    if (s.flags[i] & kSampleRejectMask) continue;
    const double d = (s.position_world[i].cast<double>() - s.camera_centre_world).norm();
    if (std::isfinite(d)) {
      sum += d;
      ++n;
    }
  }
  return n ? sum / static_cast<double>(n) : 0.0;
}

}  // namespace relume::core
