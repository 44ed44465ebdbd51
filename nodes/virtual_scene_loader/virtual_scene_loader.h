#pragma once
// virtual_scene_loader: reads a virtual scene file (relume YAML, or a dataset's objects.json) and
// publishes it once, at stamp 0: the objects' placement for the AR renderer.
//
//   outputs:  scene : VirtualScene
//   parameters:
//     file : string (required)  virtual scene file (.yaml or .json)

#include "lib/graph/node.h"
#include "msgs/virtual_scene.h"

namespace relume::nodes {

class VirtualSceneLoader : public graph::Node {
 public:
  explicit VirtualSceneLoader(const graph::NodeConfig& config);
  void Start() override;
  bool Tick() override;

 private:
  std::string file_;
  graph::OutputPort<msgs::VirtualScene>& scene_out_;
  std::shared_ptr<const msgs::VirtualScene> scene_;
  bool sent_ = false;
};

}  // namespace relume::nodes
