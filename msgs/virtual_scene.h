#pragma once
// VirtualScene: the virtual objects to insert, in the world frame.

#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "lib/geometry/triangle_mesh.h"
#include "msgs/header.h"

namespace relume::msgs {

enum class MaterialType : uint8_t { kDiffuse, kMirror, kGlossy };

struct Material {
  MaterialType type = MaterialType::kDiffuse;
  Eigen::Vector3f albedo = Eigen::Vector3f::Constant(0.8f);  // linear RGB base colour
  float roughness = 0.5f;                                    // GGX alpha = roughness^2
  float metallic = 0.0f;
};

struct VirtualObject {
  std::string name;
  std::shared_ptr<const geometry::TriangleMesh> mesh;  // object frame
  Eigen::Isometry3d world_from_object = Eigen::Isometry3d::Identity();
  Material material;
};

struct VirtualScene {
  static constexpr const char* kTypeName = "VirtualScene";
  Header header;
  std::vector<VirtualObject> objects;
};

}  // namespace relume::msgs
