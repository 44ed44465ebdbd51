#pragma once
// VirtualScene: the virtual objects to insert, in the world frame (lib/core/virtual_object.h;
// lib/render/virtual_scene.h reads them from files).
// A new message means the objects were placed anew.

#include <vector>

#include "lib/core/virtual_object.h"
#include "msgs/header.h"

namespace relume::msgs {

struct VirtualScene {
  static constexpr const char* kTypeName = "VirtualScene";
  Header header;
  std::string source;  // file it came from, for messages
  std::vector<core::VirtualObject> objects;
};

}  // namespace relume::msgs
