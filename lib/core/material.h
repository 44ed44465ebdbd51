#pragma once
// Material: what a virtual object's surface is made of. The BSDF that goes with each type is in
// lib/render/bsdf.h.
//   kDiffuse: Lambertian, albedo.
//   kMirror:  perfect specular reflection tinted by albedo.
//   kGlossy:  GGX (alpha = roughness^2) over a Lambertian lobe of weight (1 - metallic).

#include <cstdint>

#include <Eigen/Core>

namespace relume::core {

enum class MaterialType : uint8_t { kDiffuse, kMirror, kGlossy };
const char* ToString(MaterialType type);

struct Material {
  MaterialType type = MaterialType::kDiffuse;
  Eigen::Vector3f albedo = Eigen::Vector3f::Constant(0.8f);  // linear RGB base colour
  float roughness = 0.5f;                                    // GGX alpha = roughness^2
  float metallic = 0.0f;
  // True where sampling may take a specular (mirror or GGX) branch.
  bool HasSpecular() const { return type != MaterialType::kDiffuse; }
};

}  // namespace relume::core
