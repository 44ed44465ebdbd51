#pragma once
// The BSDFs of virtual objects' materials (lib/core/material.h), pbrt-v4 style: sample,
// evaluate, pdf.
//   kDiffuse: Lambertian, f = albedo / pi.
//   kMirror:  perfect specular reflection tinted by albedo.
//   kGlossy:  a Disney-principled subset: base colour, roughness, metallic. A GGX microfacet
//             lobe (alpha = roughness^2, height-correlated Smith masking, Schlick Fresnel with
//             F0 = mix(0.04, base, metallic)) over a Lambertian lobe of weight (1 - metallic),
//             scaled by what the coat does not reflect at the view, (1 - F(wo . n)). Directions
//             come from the GGX distribution of visible normals (Heitz 2018).
// Directions are in the local shading frame (normal = +z), both pointing away from the surface.

#include <cstdint>

#include <Eigen/Geometry>

#include "lib/core/material.h"

namespace relume::render {

struct BsdfSample {
  Eigen::Vector3f wi;      // local frame
  Eigen::Vector3f weight;  // f * cos(theta_i) / pdf; for the mirror, the albedo
  float pdf = 0.0f;        // 0 for a delta lobe
  bool specular = false;   // took the mirror or the GGX branch
};

// u: three uniforms (lobe choice, then the direction). Returns false where no direction leaves
// the surface (wo below it, or a GGX sample under the horizon).
bool SampleBsdf(const core::Material& m, const Eigen::Vector3f& wo, const Eigen::Vector3f& u,
                BsdfSample* out);
// f(wo, wi) and the sampling pdf of wi; zero for the mirror (a delta lobe).
Eigen::Vector3f EvalBsdf(const core::Material& m, const Eigen::Vector3f& wo,
                         const Eigen::Vector3f& wi);
float PdfBsdf(const core::Material& m, const Eigen::Vector3f& wo, const Eigen::Vector3f& wi);

// GGX pieces, exposed for the energy tests.
float GgxD(const Eigen::Vector3f& h, float alpha);
float GgxLambda(const Eigen::Vector3f& w, float alpha);

}  // namespace relume::render
