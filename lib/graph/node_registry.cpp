#include "lib/graph/node_registry.h"

#include <algorithm>
#include <sstream>

namespace relume::graph {

NodeRegistry& NodeRegistry::Global() {
  static NodeRegistry registry;
  return registry;
}

void NodeRegistry::Register(NodeTypeInfo info) {
  for (const auto& t : types_) {
    if (t.type == info.type) throw GraphError("node type '" + info.type + "' registered twice");
  }
  types_.push_back(std::move(info));
}

const NodeTypeInfo* NodeRegistry::Find(const std::string& type) const {
  for (const auto& t : types_) {
    if (t.type == type) return &t;
  }
  return nullptr;
}

std::vector<const NodeTypeInfo*> NodeRegistry::All() const {
  std::vector<const NodeTypeInfo*> out;
  for (const auto& t : types_) out.push_back(&t);
  std::sort(out.begin(), out.end(), [](auto* a, auto* b) { return a->type < b->type; });
  return out;
}

std::string DescribeParam(const ParamSpec& p) {
  std::ostringstream s;
  s << p.name << " : " << ToString(p.type);
  if (p.required) {
    s << " (required)";
  } else {
    s << " = " << p.default_text;
  }
  if (!p.unit.empty()) s << " [" << p.unit << "]";
  s << "  " << p.description;
  return s.str();
}

std::string DescribeNodeType(const NodeTypeInfo& info) {
  NodeConfig config;
  config.type = info.type;
  config.name = info.type;
  config.describe_only = true;
  std::unique_ptr<Node> node;
  std::ostringstream s;
  try {
    node = info.factory(config);
  } catch (const std::exception& e) {
    s << info.type << " — " << info.summary << "\n  (cannot list its declarations: " << e.what()
      << ")\n";
    return s.str();
  }
  s << info.type << " — " << info.summary << "\n";
  s << "  inputs:\n";
  if (node->inputs().empty()) s << "    (none: a source)\n";
  for (const auto& p : node->inputs()) {
    s << "    " << p->info().name << " : " << p->info().type_name << "  ["
      << p->default_policy().ToString() << (p->info().optional ? ", optional" : "") << "]  "
      << p->info().description << "\n";
  }
  s << "  outputs:\n";
  if (node->outputs().empty()) s << "    (none: a sink)\n";
  for (const auto& p : node->outputs()) {
    s << "    " << p->info().name << " : " << p->info().type_name << "  " << p->info().description
      << "\n";
  }
  s << "  parameters:\n";
  if (node->param_specs().empty()) s << "    (none)\n";
  for (const auto& p : node->param_specs()) s << "    " << DescribeParam(p) << "\n";
  return s.str();
}

}  // namespace relume::graph
