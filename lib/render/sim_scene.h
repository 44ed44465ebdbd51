#pragma once
// SimScene: a built-in room for the simulated camera, read from a YAML scene file. Unlike the
// room mesh that relume learns against, it knows what every surface is made of: Lambertian
// albedo, optionally a procedural world-space texture, and emission (lamps, windows).
//
//   base: ../default_scene/scene.yaml   # optional, relative to this file
//   parts:
//     - name: floor
//       quad: {corner_m: [x, y, z], edge_u_m: [..], edge_v_m: [..]}   # normal = u x v
//       # or box: {min_m: [..], max_m: [..], inward: false}
//       albedo: [r, g, b]
//       texture: {type: checker | stripes, size_m: 0.25, albedo2: [r, g, b], axis: x|y|z}
//       emission: [r, g, b]          # radiance, linear, before exposure
//
// With a base, the base's parts come first; a part named like one of them changes only the
// fields it gives (a quad or box replaces the base's geometry), any other part is added. That is
// how a variant of a room (its lamp at another power, one more lamp) stays one short file.
//
// Every error names the file, the part and the field.

#include <memory>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "lib/core/triangle_mesh.h"
#include "lib/render/scene_file_error.h"

namespace relume::render {

struct SimSurface {
  std::string name;
  Eigen::Vector3f albedo = Eigen::Vector3f::Constant(0.5f);
  enum class Texture : uint8_t { kNone, kChecker, kStripes } texture = Texture::kNone;
  float texture_size_m = 0.25f;
  int stripe_axis = 0;
  Eigen::Vector3f albedo2 = Eigen::Vector3f::Constant(0.1f);
  Eigen::Vector3f emission = Eigen::Vector3f::Zero();
  Eigen::Vector3f Albedo(const Eigen::Vector3f& x_world) const;
  bool emissive() const { return emission.maxCoeff() > 0; }
};

struct SimScene {
  std::string source;
  core::TriangleMesh mesh;              // all parts, world frame
  std::vector<uint32_t> triangle_part;  // part of each triangle
  std::vector<SimSurface> parts;
};

SimScene LoadSimScene(const std::string& path);

}  // namespace relume::render
