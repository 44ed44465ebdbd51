#pragma once
// Executor: runs a Graph, one thread per node, until every node has finished.
//
//  - End of stream: a source's Tick() returns false; its outputs close; downstream nodes drain
//    their queues, run OnEndOfStream(), and close theirs. The run ends ok.
//  - Failure: the first exception from any node aborts the graph: every queue is aborted, every
//    waiting thread released. Threads get RunOptions::shutdown_grace_s to return; those that do
//    not are named in RunResult::stuck_nodes and detached (they keep the graph alive).
//  - Interrupts: the first (SIGINT or SIGTERM) stops the sources, so the graph drains and ends
//    cleanly; the second aborts.
//  - Deadlock: if every live node waits on a queue and no message moves for
//    deadlock_timeout_s, the run fails and says who waits on what. It never hangs silently.
//  - Serial graphs (Graph::serial): every hook (Start, Tick, a callback and the release of the
//    message it was given, OnEndOfStream) runs holding the graph's one turn
//    (lib/graph/serial_turn.h), so no two nodes' code overlaps and each node's processing times
//    are measured with the machine to itself.

#include <atomic>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "lib/graph/duration_stats.h"
#include "lib/graph/graph.h"

namespace relume::graph {

struct PortStats {
  std::string port;
  std::string topic;
  std::string policy;  // inputs only
  uint64_t messages = 0;
  uint64_t dropped = 0;  // inputs only
  size_t high_water = 0;
};

struct NodeStats {
  std::string name;
  std::string type;
  std::vector<PortStats> inputs;
  std::vector<PortStats> outputs;
  uint64_t calls = 0;  // callbacks or ticks
  double total_ms = 0, p50_ms = 0, p90_ms = 0, p99_ms = 0, max_ms = 0;
  // Per DurationStats::kWindowCalls calls: p50, p99 and max, for drift over a long run.
  std::vector<DurationStats::Window> windows;
};

struct RunOptions {
  double shutdown_grace_s = 1.0;
  double deadlock_timeout_s = 5.0;
  // After a node throws, the sources stop and the other nodes get this long to finish what they
  // already accepted before everything is aborted.
  double failure_drain_s = 2.0;
  // Incremented by a signal handler; read, never written, by the executor.
  const std::atomic<int>* interrupts = nullptr;
};

struct RunResult {
  bool ok = true;
  bool interrupted = false;
  std::string failed_node;  // first node that threw, or "" for a deadlock
  std::string error;
  std::vector<std::string> stuck_nodes;
  std::vector<NodeStats> stats;
  double wall_s = 0;
};

RunResult RunGraph(const std::shared_ptr<Graph>& graph, const RunOptions& options = {});

std::string FormatStats(const RunResult& result);
nlohmann::json StatsToJson(const RunResult& result);

}  // namespace relume::graph
