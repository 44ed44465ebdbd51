#pragma once
// ArFrameStats: what rendering one AR frame did and cost, beside the frame itself.

#include <cstdint>
#include <memory>

#include <Eigen/Core>

#include "lib/core/emitter.h"

#include "msgs/header.h"

namespace relume::msgs {

// The HDR compensation's fit (method.md section 4): rho, and alpha_loss where models saturate.
struct HdrFitSummary {
  Eigen::Vector3f rho = Eigen::Vector3f::Zero();
  float alpha_loss = 0;
  bool alpha_identified = false;
  uint64_t saturated_models = 0;
  uint64_t pixels = 0;  // local pixels the fit used
  double ms = 0;        // gathering their irradiance rays, and the solve
};

struct ArFrameStats {
  static constexpr const char* kTypeName = "ArFrameStats";
  Header header;        // the frame's
  bool traced = false;  // false: the frame passed through untouched
  bool fitted = false;  // the fit ran on this frame
  bool has_fit = false;
  HdrFitSummary fit;  // the fit in use, when has_fit
  int spp = 0;
  bool denoise = false;
  double render_ms = 0, denoise_ms = 0, fit_ms = 0, total_ms = 0;
  uint64_t pixels = 0, pixels_traced = 0, rays = 0, missing_queries = 0, specular_events = 0;
  uint64_t distant_bytes = 0;  // what the distant radiance holds besides the field (envmap)
  uint64_t shadow_rays = 0;    // towards emitters
  // The camera gain (RGB, over the field's units) the added light was composited at.
  Eigen::Vector3f gain_rgb = Eigen::Vector3f::Ones();
  // The emitters the frame was lit by; null where none. Their reflectances include the local
  // surfaces'.
  std::shared_ptr<const core::EmitterSet> emitters;
};

}  // namespace relume::msgs
