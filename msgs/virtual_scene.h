#pragma once
// VirtualScene: the virtual objects to insert, in the world frame (lib/render/virtual_scene.h).
// A new message means the objects were placed anew.

#include <vector>

#include "lib/render/virtual_scene.h"
#include "msgs/header.h"

namespace relume::msgs {

struct VirtualScene {
  static constexpr const char* kTypeName = "VirtualScene";
  Header header;
  std::string source;  // file it came from, for messages
  std::vector<render::VirtualObject> objects;
};

}  // namespace relume::msgs
