#pragma once
// Emitter fit (method.md section 6): find the parts of the room whose light saturated the camera,
// and recover their radiance from the light the rest of the room reflects.
//
// Detection. A model saturated where its intercept exceeds tau_max in some channel, or nearly all
// the samples it learned were clipped (LocalModel::SaturatedChannels: a photometric gain above 1
// divides a clipped sample below tau_max). A room-mesh triangle emits when most of the models on
// it saturated; emitting triangles that share a vertex form one emitter (core::Emitter), facing
// the side its models were seen from.
//
// Recovery. Every unsaturated model i, at x_i with radiance L_i, is a measurement
//   pi L_i = rho(x_i) (E_u(x_i) + sum_k F_k(x_i) L_k),
// where E_u is the irradiance from the rest of the room (cosine-sampled rays, the field at their
// hits, emitters left out), F_k = integral over emitter k of cos_x cos_e / r^2 V dA (area samples,
// visibility traced on the mesh) and L_k emitter k's radiance. One reflectance per planar
// region of the mesh (touching coplanar triangles: a wall is one region whether the mesh makes it
// of two triangles or, fused, of hundreds), rho_t in [0, 1], couples the points of a surface:
// where a surface has points at
// different ratios F_k / E_u, rho_t and L_k separate (and rho <= 1 bounds L_k from below
// everywhere). Each channel is solved on its own by Ceres, with a Cauchy loss on the relative
// residuals and a weak prior pulling each rho_t towards 0.5. A channel whose models mostly did
// not saturate is measured, not fitted. An emitter is reported as not identified, with why,
// where the data cannot fix it: its light reaches no measured surface in a share that matters,
// the fit leaves it at its lower bound, or its uncertainty is too large; its radiance is then
// the lower bound, never a silent guess.

#include <cstdint>
#include <vector>

#include "lib/core/emitter.h"
#include "lib/core/triangle_mesh.h"
#include "lib/geometry/embree_scene.h"
#include "lib/illum/illumination_field.h"

namespace relume::illum {

struct EmitterFitParams {
  float tau_max = 0.95f;  // LocalModel::SaturatedChannels's threshold on the intercepts
  // A triangle emits when at least this share of the models on it saturated, and at least
  // min_saturated_models did.
  double min_saturated_share = 0.5;
  size_t min_saturated_models = 3;
  int points = 1200;  // unsaturated models measured
  // Per point, for E_u. Its noise is an error in a regressor of the fit, which biases the
  // fitted radiances up: on the default sim scene 64 rays read the lamp 8 to 11 % high, 256
  // within 3 % (with the unseen directions below at scale 1; bench/README.md).
  int irradiance_rays = 256;
  int emitter_samples = 16;  // per point and emitter, for F_k
  // The directions of E_u that find no estimate (surfaces the camera has not seen: 41 % of them
  // after the sim scenes' 40-frame sweeps, 4 % on room_a) are read at the mean radiance of the
  // point's other directions, times a scale per channel that the fit solves for, in
  // [0, max_unseen_scale], with the weak prior pulling it to 1, where they carry more than
  // min_unseen_share of the points' irradiance. What a sweep leaves unseen (under the table,
  // round the corners) is darker than what it sees: at scale 1, E_u read 6 to 12 % high on
  // spot_and_panel and the emitters took the excess; the fit puts it at 0.6 to 0.8 on the sim
  // scenes (bench/README.md). Below the share the scale is poorly determined (fitted there,
  // room_a read 0.2 to 0.35 and room_c 0.6 to 1.0, from 4 to 5 % of the light) and is left at 1.
  double min_unseen_share = 0.1;
  double max_unseen_scale = 1.0;
  double rho_prior = 0.5;  // where the weak prior pulls each triangle's reflectance
  double rho_prior_weight = 0.05;
  double cauchy_scale = 0.1;  // of the relative residuals
  // One reflectance per planar region (PlanarRegions): touching triangles within
  // region_normal_deg of the region's first (largest) one and within region_plane_m of its
  // plane. The fit is then the same however finely the mesh is cut (a fused mesh cuts one wall
  // into hundreds of triangles); a material boundary inside one plane is not seen.
  double region_normal_deg = 10;
  double region_plane_m = 0.02;
  // Identification: an emitter whose largest share of a point's irradiance stays below
  // min_irradiance_share, or whose relative uncertainty exceeds max_relative_uncertainty, is
  // not identified.
  double min_irradiance_share = 0.05;
  double max_relative_uncertainty = 0.3;
  // A point is unexplained where its implied reflectance pi L / (E_u + sum_k F_k L_k) exceeds
  // this (1 plus a margin for the noise of E_u).
  double unexplained_rho = 1.25;
  // Unexplained light is reported where more than this share of the points are unexplained.
  double unexplained_share = 0.01;
  // The radiance of the top camera code, in the field's units (1 / exposure): no emitter is
  // dimmer.
  double saturation_level = 1.0;
  uint64_t seed = 3;
  // A fit of at most this many parameters (a reflectance per planar region, the emitters'
  // radiances, the unseen scale) solves the dense normal equations: a few dozen (19 on room_c, 32
  // on room_a's fused mesh) take a quarter to a third less time an iteration than Schur
  // elimination, to the same solution (emitter_bench). Beyond it (a mesh of many small regions)
  // the reflectances are eliminated, which leaves an emitters-by-emitters system; each residual
  // holds one region's rho. 0: always eliminate.
  size_t dense_parameters_max = 64;
};

// Throws core::ParamError naming the first parameter it cannot work with.
void Validate(const EmitterFitParams& params);

// The mesh's planar regions, one id per triangle: triangles joined, from the largest first, to a
// seed while they touch the region (a shared vertex, welded at 0.1 mm), face within normal_deg of
// the seed and lie within plane_m of its plane. A wall is one region whether it is two triangles
// or thousands (a fused mesh); a curved surface becomes patches.
std::vector<int32_t> PlanarRegions(const core::TriangleMesh& mesh, double normal_deg,
                                   double plane_m);

// Throws core::ParamError for parameters it cannot work with. The mesh is the one room_scene was
// built from (its triangle ids are the scene's primitive ids).
core::EmitterSet FitEmitters(const core::TriangleMesh& room,
                             const geometry::EmbreeScene& room_scene,
                             const IlluminationField& field, const EmitterFitParams& params);

}  // namespace relume::illum
