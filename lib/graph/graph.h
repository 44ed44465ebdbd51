#pragma once
// Graph: nodes created from a LaunchDescription and wired by topic. BuildGraph rejects what
// cannot run, each time with a LaunchError naming the file, line and key:
//   - an unknown node type, an unknown or ill-typed parameter;
//   - a remap or queue entry for a port the node does not have;
//   - an input whose topic no node publishes;
//   - a topic joining ports of different message types.
// An output nobody subscribes to is allowed; its messages go nowhere.
//
// A node that only forwards one input to one output unchanged (Node::forwarding(): a
// pose_tracker in passthrough mode) is left out of the graph, its readers reading its input's
// topic instead: the messages and their order are the same, without a thread and a hop that the
// run cannot use. It stays where that could change what its readers get: where its output's
// topic has another publisher, or its input's topic none (the error then names it).

#include <atomic>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "lib/graph/launch_file.h"
#include "lib/graph/message_queue.h"
#include "lib/graph/node.h"
#include "lib/graph/node_registry.h"
#include "lib/graph/port.h"

namespace relume::graph {

// What the executor needs per node, beside the node itself.
struct NodeSlot {
  std::unique_ptr<Node> node;
  WakeSignal inbox;  // notified by each of the node's input queues
  std::atomic<bool> blocked_on_output{false};
  std::atomic<bool> waiting_for_input{false};
};

struct Graph {
  std::string file;
  RunMode mode = RunMode::kLockstep;
  bool serial = false;                           // LaunchDescription::serial
  std::vector<std::unique_ptr<NodeSlot>> slots;  // launch-file order
  std::map<std::string, std::shared_ptr<Topic>> topics;
  struct LeftOut {
    std::string node;  // Node::Context()
    std::string from_topic, to_topic;
  };
  std::vector<LeftOut> left_out;      // forwarding nodes left out, in launch-file order
  std::atomic<uint64_t> progress{0};  // pushes and pops, read by the deadlock watchdog
};

std::shared_ptr<Graph> BuildGraph(const LaunchDescription& launch,
                                  const NodeRegistry& registry = NodeRegistry::Global());

}  // namespace relume::graph
