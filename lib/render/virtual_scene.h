#pragma once
// Virtual objects to insert into a real room, and the scene files that describe them.
//
// Two formats are read:
//   - relume's YAML scene file:
//       objects:
//         - name: ball
//           mesh: ball.ply                 # relative to the scene file, or
//           primitive: {sphere: {radius_m: 0.1, segments: 48}}   # or {box: {size_m: [x, y, z]}}
//           translation_m: [x, y, z]       # world_from_object; defaults to the identity
//           rotation_rpy_deg: [roll, pitch, yaw]
//           scale: 1.0
//           material: {type: glossy, albedo: [r, g, b], roughness: 0.3, metallic: 1.0}
//   - the reference datasets' virtual/objects.json (name, mesh, frame: world, material with type
//     diffuse | mirror | glossy, albedo, roughness, distribution: ggx). A "glossy" object there
//     is a tinted GGX reflector with no diffuse part, as Blender's Glossy BSDF is: metallic 1.
// Every error names the file, the object and the field.

#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "lib/core/virtual_object.h"
#include "lib/render/scene_file_error.h"

namespace relume::render {

// Reads .json (dataset format) or .yaml / .yml (relume format).
std::vector<core::VirtualObject> LoadVirtualScene(const std::string& path);

// The mesh in the world frame (vertices transformed).
core::TriangleMesh WorldMesh(const core::VirtualObject& object);

}  // namespace relume::render
