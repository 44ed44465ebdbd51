#include "nodes/virtual_scene_loader/virtual_scene_loader.h"

#include <iostream>

#include "lib/graph/node_registry.h"
#include "lib/render/virtual_scene.h"

namespace relume::nodes {

VirtualSceneLoader::VirtualSceneLoader(const graph::NodeConfig& config)
    : Node(config),
      file_(DeclareRequiredParam<std::string>("file", "", "virtual scene file (.yaml or .json)")),
      scene_out_(DeclareOutput<msgs::VirtualScene>("scene", "the virtual objects, once")) {}

void VirtualSceneLoader::Start() {
  auto scene = std::make_shared<msgs::VirtualScene>();
  scene->header = {0, 0, "world"};
  scene->source = file_;
  scene->objects = render::LoadVirtualScene(file_);
  std::cerr << "relume: " << Context() << ": " << scene->objects.size() << " virtual objects from "
            << file_ << "\n";
  scene_ = scene;
}

bool VirtualSceneLoader::Tick() {
  if (sent_) return false;
  sent_ = true;
  scene_out_.Publish(scene_);
  return false;
}

}  // namespace relume::nodes

RELUME_REGISTER_NODE(relume::nodes::VirtualSceneLoader, "virtual_scene_loader",
                     "Loads virtual objects (YAML scene file or objects.json) and publishes them")
