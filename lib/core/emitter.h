#pragma once
// Emitters: the parts of the room whose light saturates the camera (method.md section 6). Their
// radiance is above what a pixel can hold, so the learned field only bounds it from below; an
// emitter fit (lib/illum/emitter_fit.h) recovers it from the light the rest of the room
// reflects. An EmitterSet travels with the illumination snapshot it was fitted to.

#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace relume::core {

struct Emitter {
  std::vector<uint32_t> triangles;  // room-mesh triangles that emit, towards normal_world
  double area_m2 = 0;
  Eigen::Vector3f normal_world = Eigen::Vector3f::UnitZ();  // area-weighted, into the room
  Eigen::Vector3f centroid_world = Eigen::Vector3f::Zero();
  // Linear RGB, camera units (the learned field's). Where !identified, it is the lower bound.
  Eigen::Vector3f radiance_rgb = Eigen::Vector3f::Zero();
  Eigen::Vector3f radiance_lower_rgb = Eigen::Vector3f::Zero();  // what saturation alone says
  // Bit c: channel c saturated in most of the emitter's models, so that radiance_lower_rgb[c]
  // only bounds it and the fit solves for it; clear: the channel was measured.
  uint8_t saturated_channels = 0;
  bool identified = false;
  // One standard deviation over the estimate, from the fit's curvature (largest channel).
  double relative_uncertainty = 0;
  // The share of the fitted points' irradiance this emitter gives, at the point where it gives
  // the most: a measure of how much the data can say about it.
  double max_irradiance_share = 0;
  size_t saturated_models = 0;
  std::string why;  // why it is not identified, plainly
};

struct EmitterSet {
  uint64_t field_version = 0;  // of the field it was fitted to
  std::vector<Emitter> emitters;
  std::vector<int32_t> triangle_emitter;  // per room-mesh triangle: its emitter, or -1
  // Per room-mesh triangle, its fitted Lambertian reflectance (linear RGB); NaN where the fit had
  // no point on it.
  std::vector<Eigen::Vector3f> triangle_rho;
  Eigen::Vector3f median_rho = Eigen::Vector3f::Constant(0.5f);  // over fitted triangles
  size_t points = 0;                                             // measurements the fit used
  double fit_ms = 0;                                             // gathering them and solving
  double rms_relative_residual = 0;
  // The share of the points' irradiance from directions that found no estimate, and the scale
  // the fit gave their light against the mean of the others (lib/illum/emitter_fit.h).
  double unseen_share = 0;
  Eigen::Vector3f unseen_scale_rgb = Eigen::Vector3f::Ones();
  // Light the found emitters cannot explain: the measured points that, lit by the room and the
  // fitted emitters alone, would reflect more than they receive (reflectance > 1), and where
  // they are (their centroid weighted by the light each lacks). Many of them mean an emitter the
  // camera has not seen (or one it saw too little to find); the fitted radiances are then too high,
  // since they take its light for theirs.
  size_t unexplained_points = 0;
  Eigen::Vector3f unexplained_centroid_world = Eigen::Vector3f::Zero();
  bool unexplained_light = false;  // more of them than noise explains

  bool empty() const { return emitters.empty(); }
};

}  // namespace relume::core
