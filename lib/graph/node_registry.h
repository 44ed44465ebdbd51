#pragma once
// NodeRegistry: node types by name, so that a launch file can create them. A node's .cpp ends
// with one line,
//   RELUME_REGISTER_NODE(relume::nodes::DatasetReplay, "dataset_replay", "Replays a TUM log");
// which registers it when the program starts. Node sources are linked as an object library so
// that the linker keeps these registrations.

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "lib/graph/node.h"

namespace relume::graph {

using NodeFactory = std::function<std::unique_ptr<Node>(const NodeConfig&)>;

struct NodeTypeInfo {
  std::string type;
  std::string summary;
  NodeFactory factory;
};

class NodeRegistry {
 public:
  static NodeRegistry& Global();
  void Register(NodeTypeInfo info);
  const NodeTypeInfo* Find(const std::string& type) const;
  std::vector<const NodeTypeInfo*> All() const;  // sorted by type

 private:
  std::vector<NodeTypeInfo> types_;
};

struct NodeRegistrar {
  NodeRegistrar(const char* type, const char* summary, NodeFactory factory) {
    NodeRegistry::Global().Register(NodeTypeInfo{type, summary, std::move(factory)});
  }
};

// Human-readable listing of one type's ports and parameters, from its declarations: what
// `relume nodes` prints. Each parameter is one DescribeParam line,
//   name : type = default [unit]  description      (or "name : type (required) ...")
// which is also how a node's header tables it.
std::string DescribeNodeType(const NodeTypeInfo& info);
std::string DescribeParam(const ParamSpec& spec);

}  // namespace relume::graph

#define RELUME_CONCAT_INNER(a, b) a##b
#define RELUME_CONCAT(a, b) RELUME_CONCAT_INNER(a, b)
#define RELUME_REGISTER_NODE(Class, type_name, summary)                                    \
  namespace {                                                                              \
  const ::relume::graph::NodeRegistrar RELUME_CONCAT(relume_node_registrar_, __COUNTER__){ \
      type_name, summary,                                                                  \
      [](const ::relume::graph::NodeConfig& c) -> std::unique_ptr<::relume::graph::Node> { \
        return std::make_unique<Class>(c);                                                 \
      }};                                                                                  \
  }
