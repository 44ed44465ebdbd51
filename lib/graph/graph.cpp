#include "lib/graph/graph.h"

#include <set>

namespace relume::graph {

namespace {

std::string KnownTypes(const NodeRegistry& registry) {
  std::string list;
  for (const auto* t : registry.All()) list += (list.empty() ? "" : ", ") + t->type;
  return list;
}

std::string Endpoint(const Node& node, const std::string& dir, const PortInfo& port) {
  return node.Context() + " " + dir + " '" + port.name + "' (" + port.type_name + ")";
}

// Leaves out each node that only forwards an input to an output where that changes nothing its
// readers get (graph.h); entries stays parallel to graph->slots.
void LeaveOutForwarders(Graph* graph, std::vector<const NodeEntry*>* entries) {
  std::map<std::string, int> publishers;
  for (const auto& slot : graph->slots) {
    for (const auto& out : slot->node->outputs()) ++publishers[out->topic_name()];
  }
  for (size_t i = 0; i < graph->slots.size();) {
    const Node& node = *graph->slots[i]->node;
    const auto& f = node.forwarding();
    const bool single = node.inputs().size() == 1 && node.outputs().size() == 1 && f &&
                        node.inputs()[0]->info().name == f->input &&
                        node.outputs()[0]->info().name == f->output &&
                        node.inputs()[0]->info().type == node.outputs()[0]->info().type;
    if (!single) {
      ++i;
      continue;
    }
    const std::string from = node.inputs()[0]->topic(), to = node.outputs()[0]->topic_name();
    if (from == to || publishers[to] != 1 || publishers[from] == 0) {
      ++i;
      continue;
    }
    for (const auto& other : graph->slots) {
      for (const auto& in : other->node->inputs()) {
        if (in->topic() == to) in->set_topic(from);
      }
    }
    --publishers[to];
    graph->left_out.push_back({node.Context(), from, to});
    graph->slots.erase(graph->slots.begin() + static_cast<std::ptrdiff_t>(i));
    entries->erase(entries->begin() + static_cast<std::ptrdiff_t>(i));
  }
}

}  // namespace

std::shared_ptr<Graph> BuildGraph(const LaunchDescription& launch, const NodeRegistry& registry) {
  auto graph = std::make_shared<Graph>();
  graph->file = launch.file;
  graph->mode = launch.mode;
  graph->serial = launch.serial;

  // 1. Create the nodes; their constructors validate their own parameters.
  for (const auto& entry : launch.nodes) {
    const NodeTypeInfo* info = registry.Find(entry.type);
    if (!info) {
      throw LaunchError(entry.where, "node '" + entry.name + "': unknown node type '" + entry.type +
                                         "'; known types: " + KnownTypes(registry));
    }
    NodeConfig config;
    config.type = entry.type;
    config.name = entry.name;
    config.params = entry.params;
    config.where = entry.where;
    config.mode = launch.mode;
    auto slot = std::make_unique<NodeSlot>();
    try {
      slot->node = info->factory(config);
    } catch (const LaunchError&) {
      throw;
    } catch (const std::exception& e) {
      throw LaunchError(entry.where, "node '" + entry.name + "' (" + entry.type + "): " + e.what());
    }
    Node& node = *slot->node;
    for (const auto& key : node.UnusedParams()) {
      std::string declared;
      for (const auto& s : node.param_specs()) declared += (declared.empty() ? "" : ", ") + s.name;
      throw LaunchError(entry.params.at(key).where,
                        node.Context() + ": unknown parameter '" + key +
                            "'; declared: " + (declared.empty() ? "(none)" : declared));
    }
    auto has_port = [&](const std::string& port, bool inputs_only) {
      for (const auto& p : node.inputs()) {
        if (p->info().name == port) return true;
      }
      if (!inputs_only) {
        for (const auto& p : node.outputs()) {
          if (p->info().name == port) return true;
        }
      }
      return false;
    };
    for (const auto& [port, remap] : entry.remap) {
      if (!has_port(port, false)) {
        throw LaunchError(remap.where, node.Context() + ": remap of unknown port '" + port + "'");
      }
    }
    for (const auto& [port, q] : entry.queues) {
      if (!has_port(port, true)) {
        throw LaunchError(q.where,
                          node.Context() + ": queue for unknown input port '" + port + "'");
      }
    }
    auto topic_of = [&](const std::string& port) {
      auto it = entry.remap.find(port);
      return it == entry.remap.end() ? port : it->second.topic;
    };
    for (const auto& p : node.inputs()) p->set_topic(topic_of(p->info().name));
    for (const auto& p : node.outputs()) p->set_topic_name(topic_of(p->info().name));
    graph->slots.push_back(std::move(slot));
  }

  // 2. Forwarding nodes left out, their readers moved to their inputs' topics.
  std::vector<const NodeEntry*> entries;
  for (const auto& entry : launch.nodes) entries.push_back(&entry);
  LeaveOutForwarders(graph.get(), &entries);

  // 3. Topics from the publishers; a second publisher must agree on the type.
  std::map<std::string, std::pair<const Node*, const PortInfo*>> first_publisher;
  for (const auto& slot : graph->slots) {
    for (const auto& out : slot->node->outputs()) {
      const std::string& name = out->topic_name();
      auto it = graph->topics.find(name);
      if (it == graph->topics.end()) {
        graph->topics[name] =
            std::make_shared<Topic>(name, out->info().type, out->info().type_name);
        first_publisher[name] = {slot->node.get(), &out->info()};
      } else if (it->second->type != out->info().type) {
        const auto& [other, other_port] = first_publisher[name];
        throw LaunchError(slot->node->config().where,
                          "topic '" + name + "' has publishers of different types: " +
                              Endpoint(*other, "output", *other_port) + " and " +
                              Endpoint(*slot->node, "output", out->info()));
      }
    }
  }

  // 4. One queue per input, joined to its topic.
  for (size_t i = 0; i < graph->slots.size(); ++i) {
    NodeSlot& slot = *graph->slots[i];
    const NodeEntry& entry = *entries[i];
    for (const auto& in : slot.node->inputs()) {
      const std::string& name = in->topic();
      auto remap = entry.remap.find(in->info().name);
      const SourceLocation& where =
          remap != entry.remap.end() ? remap->second.where : slot.node->config().where;
      auto it = graph->topics.find(name);
      if (it == graph->topics.end() && in->info().optional) {
        auto closed = std::make_shared<MessageQueue>(name, in->info().type, in->default_policy(),
                                                     &slot.inbox, &graph->progress);
        closed->Close();
        in->set_queue(closed);
        continue;
      }
      if (it == graph->topics.end()) {
        throw LaunchError(where, Endpoint(*slot.node, "input", in->info()) +
                                     " subscribes to topic '" + name +
                                     "', which no node publishes");
      }
      Topic& topic = *it->second;
      if (topic.type != in->info().type) {
        const auto& [pub, pub_port] = first_publisher[name];
        throw LaunchError(
            where, "topic '" + name + "' joins " + Endpoint(*pub, "output", *pub_port) + " to " +
                       Endpoint(*slot.node, "input", in->info()) + ": the message types differ");
      }
      QueuePolicy policy = in->default_policy();
      auto q = entry.queues.find(in->info().name);
      if (q != entry.queues.end()) policy = q->second.policy;
      // Lockstep processes every message in order: nothing may be dropped.
      if (graph->mode == RunMode::kLockstep) policy = QueuePolicy::Blocking(policy.capacity);
      auto queue = std::make_shared<MessageQueue>(name, in->info().type, policy, &slot.inbox,
                                                  &graph->progress);
      topic.subscribers.push_back(queue);
      in->set_queue(queue);
    }
  }

  // 5. Bind the publishers.
  for (const auto& slot : graph->slots) {
    for (const auto& out : slot->node->outputs()) {
      auto topic = graph->topics.at(out->topic_name());
      topic->open_publishers.fetch_add(1);
      out->Bind(topic, &slot->blocked_on_output);
    }
  }
  return graph;
}

}  // namespace relume::graph
