#pragma once
// HDR compensation (method.md section 4, paper Sec. V-A): fit the local reflectance rho and the
// radiance alpha_loss lost above the saturation level, once per object placement.
//
// For a local real pixel with background value I_B and surface point x, the Lambertian model is
//   I_B = L_o(x) = (rho / pi) * integral of L_i cos dw.
// With n_t cosine-weighted directions (pdf = cos / pi) the estimator is
//   L_o ~= rho * (1 / n_t) * sum_i L_i,
// (not pi rho / n_t sum L_i cos, which is the uniform-hemisphere form with a missing factor 2).
// Each L_i is Eq. 4 at the hit, HDR-compensated, and so affine in alpha_loss:
// L_i = A_i + alpha_loss * B_i. The fit minimises sum_p |I_B - rho (A_p + alpha_loss B_p)| (L1,
// through Ceres' SoftLOne loss) with rho in [0, 1] and tau_max + alpha_loss >= 1. Without
// saturated models B = 0 and alpha_loss is not identified: only rho is fitted.

#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "lib/core/radiance_field.h"
#include "lib/geometry/pixel_rays.h"
#include "lib/render/ar_scene.h"

namespace relume::render {

struct HdrFitParams {
  int n_t = 2048;           // irradiance rays per pixel
  int max_pixels = 256;     // local pixels used, evenly spread
  float tau_max = 0.95f;    // saturation level of a model's intercept
  float alpha_max = 50.0f;  // upper bound of alpha_loss
  double l1_scale = 1e-3;   // SoftLOne transition: below it the loss is quadratic
  uint64_t seed = 7;
};

// One local pixel: I_B ~= rho .* (A + alpha_loss * B), linear RGB.
struct HdrObservation {
  Eigen::Vector3f I_B;
  Eigen::Vector3f A;
  Eigen::Vector3f B;
};

struct HdrFitResult {
  Eigen::Vector3f rho = Eigen::Vector3f::Constant(0.5f);
  float alpha_loss = 0.05f;
  bool alpha_identified = false;
  size_t observations = 0;
  size_t saturated_models = 0;
  double initial_cost = 0, final_cost = 0;
  double ms = 0;
  std::string summary;
};

// The local pixels of a view (real room hits inside Omega_L, background not saturated), with
// their A and B from n_t rays each.
std::vector<HdrObservation> GatherHdrObservations(
    const ArScene& scene, const core::RadianceField& field, const geometry::PixelRayTable& rays,
    const Eigen::Isometry3d& world_from_camera, const cv::Mat& background_linear_bgr,
    const cv::Mat& saturated_mask, const HdrFitParams& params);

// Fits rho (and alpha_loss when fit_alpha and some B > 0). Throws std::invalid_argument when
// there are no observations.
HdrFitResult FitRhoAlpha(const std::vector<HdrObservation>& observations,
                         const HdrFitParams& params, bool fit_alpha);

}  // namespace relume::render
