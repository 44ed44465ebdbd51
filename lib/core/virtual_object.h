#pragma once
// VirtualObject: one object to insert into the real room: its mesh in its own frame, where it
// stands in the world, and its material. lib/render/virtual_scene.h reads them from files.

#include <memory>
#include <string>

#include <Eigen/Geometry>

#include "lib/core/material.h"
#include "lib/core/triangle_mesh.h"

namespace relume::core {

struct VirtualObject {
  std::string name;
  std::shared_ptr<const TriangleMesh> mesh;  // object frame
  Eigen::Isometry3d world_from_object = Eigen::Isometry3d::Identity();
  Material material;
};

}  // namespace relume::core
