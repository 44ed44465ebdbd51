#include "lib/graph/executor.h"

#include <pthread.h>
#include <algorithm>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <iomanip>
#include <mutex>
#include <sstream>
#include <thread>

#include <nlohmann/json.hpp>

#include "lib/core/stats.h"
#include "lib/graph/serial_turn.h"

namespace relume::graph {

namespace {

using Clock = std::chrono::steady_clock;

struct Shared {
  SerialTurn turn;  // taken around every hook in a serial graph
  std::atomic<bool> stop_sources{false};
  std::atomic<bool> abort{false};
  std::mutex mutex;
  std::condition_variable changed;
  std::string failed_node;
  std::string error;
  int done = 0;

  void Fail(const std::string& node, const std::string& what) {
    {
      std::lock_guard<std::mutex> lock(mutex);
      if (error.empty()) {
        failed_node = node;
        error = what;
      }
    }
    changed.notify_all();
  }
};

struct ThreadState {
  DurationStats durations;
  std::atomic<bool> done{false};
};

// Index of the input to pop next, or -1. Sets *all_finished when no input can ever deliver.
int ChooseInput(const Node& node, bool lockstep, bool* all_finished) {
  *all_finished = true;
  int best = -1;
  int64_t best_stamp = 0;
  bool waiting = false;
  const auto& inputs = node.inputs();
  for (size_t i = 0; i < inputs.size(); ++i) {
    MessageQueue::Peek p = inputs[i]->queue()->Look();
    if (p.head_stamp_ns) {
      *all_finished = false;
      if (best < 0 || *p.head_stamp_ns < best_stamp) {
        best = static_cast<int>(i);
        best_stamp = *p.head_stamp_ns;
      }
    } else if (!p.closed) {
      *all_finished = false;
      waiting = true;
    }
  }
  // Lockstep waits until every open input has a head, so the choice never depends on timing.
  if (lockstep && waiting) return -1;
  return best;
}

// A failed node reads no more: its queues stop accepting, so that a publisher into a full
// blocking one is released (and can see the sources' stop) instead of waiting out the drain.
void AbandonInputs(Node& node) {
  for (const auto& in : node.inputs()) in->queue()->Abort();
}

void RunNode(NodeSlot* slot, Shared* shared, ThreadState* state, RunMode mode, SerialTurn* turn) {
  Node& node = *slot->node;
  auto timed = [&](auto&& fn) {
    ScopedTurn hold(turn);
    auto t0 = Clock::now();
    fn();
    state->durations.Add(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
  };
  try {
    {
      ScopedTurn hold(turn);
      node.Start();
    }
    if (node.is_source()) {
      bool more = true;
      while (more && !node.StopRequested()) timed([&] { more = node.Tick(); });
    } else {
      const bool lockstep = mode == RunMode::kLockstep;
      while (true) {
        int chosen = -1;
        bool all_finished = false;
        {
          std::unique_lock<std::mutex> lock(slot->inbox.mutex());
          slot->waiting_for_input.store(true);
          slot->inbox.cv().wait(lock, [&] {
            if (shared->abort.load()) return true;
            chosen = ChooseInput(node, lockstep, &all_finished);
            return chosen >= 0 || all_finished;
          });
          slot->waiting_for_input.store(false);
        }
        if (shared->abort.load() || chosen < 0) break;
        std::optional<Envelope> e = node.inputs()[chosen]->queue()->TryPop();
        if (!e) continue;
        // Let go inside the turn: the last holder's release may free a large payload (a
        // learner's field, a frame's samples), which is this node's work and in a serial graph
        // must not run beside the next node's hook.
        timed([&] {
          node.inputs()[chosen]->Dispatch(*e);
          e.reset();
        });
      }
    }
    if (!shared->abort.load()) {
      ScopedTurn hold(turn);
      node.OnEndOfStream();
    }
  } catch (const std::exception& ex) {
    shared->Fail(node.name(), ex.what());
    AbandonInputs(node);
  } catch (...) {
    shared->Fail(node.name(), "unknown exception");
    AbandonInputs(node);
  }
  for (const auto& out : node.outputs()) out->Finish();
  state->done.store(true);
  {
    std::lock_guard<std::mutex> lock(shared->mutex);
    ++shared->done;
  }
  shared->changed.notify_all();
}

void AbortAll(Graph& graph, Shared& shared) {
  shared.abort.store(true);
  for (const auto& [name, topic] : graph.topics) {
    for (const auto& q : topic->subscribers) q->Abort();
  }
}

std::string DescribeWaits(const Graph& graph) {
  std::string s;
  for (const auto& slot : graph.slots) {
    const Node& n = *slot->node;
    if (slot->blocked_on_output.load()) {
      s += "\n  " + n.Context() + " waits to publish into a full blocking queue";
    } else if (slot->waiting_for_input.load()) {
      std::string topics;
      for (const auto& in : n.inputs()) {
        if (in->queue()->Empty() && !in->queue()->Closed()) {
          topics += (topics.empty() ? "" : ", ") + in->topic();
        }
      }
      s += "\n  " + n.Context() + " waits for input on " + (topics.empty() ? "?" : topics);
    }
  }
  return s;
}

}  // namespace

RunResult RunGraph(const std::shared_ptr<Graph>& graph, const RunOptions& options) {
  auto shared = std::make_shared<Shared>();
  const size_t n = graph->slots.size();
  std::vector<std::shared_ptr<ThreadState>> states;
  std::vector<std::thread> threads;
  const auto t_start = Clock::now();
  for (auto& slot : graph->slots)
    slot->node->AttachStopFlags(&shared->stop_sources, &shared->abort);
  for (size_t i = 0; i < n; ++i) {
    auto state = std::make_shared<ThreadState>();
    states.push_back(state);
    // The thread keeps the graph and its bookkeeping alive, in case it must be detached.
    threads.emplace_back([graph, shared, state, slot = graph->slots[i].get()] {
      // Named after its node (the kernel keeps 15 characters), so that top -H, perf and gdb
      // tell the nodes' threads apart.
      pthread_setname_np(pthread_self(), slot->node->name().substr(0, 15).c_str());
      RunNode(slot, shared.get(), state.get(), graph->mode,
              graph->serial ? &shared->turn : nullptr);
    });
  }

  RunResult result;
  uint64_t last_progress = graph->progress.load();
  auto last_move = Clock::now();
  std::optional<Clock::time_point> abort_time, drain_start;
  while (true) {
    {
      std::unique_lock<std::mutex> lock(shared->mutex);
      shared->changed.wait_for(lock, std::chrono::milliseconds(20));
      if (shared->done == static_cast<int>(n)) break;
    }
    const auto now = Clock::now();
    bool failed;
    {
      std::lock_guard<std::mutex> lock(shared->mutex);
      failed = !shared->error.empty();
    }
    if (options.interrupts) {
      int k = options.interrupts->load();
      if (k >= 1 && !shared->stop_sources.load()) {
        result.interrupted = true;
        shared->stop_sources.store(true);
      }
      if (k >= 2 && !abort_time) {
        shared->Fail("", "interrupted twice: aborting");
        AbortAll(*graph, *shared);
        abort_time = now;
      }
    }
    if (failed && !drain_start && !abort_time) {
      // A node failed: stop the sources and let what the other nodes already accepted drain
      // through them (a recorder keeps every frame it was handed, a learner saves what it has
      // learned); abort only if that does not end within failure_drain_s.
      shared->stop_sources.store(true);
      drain_start = now;
    }
    if (drain_start && !abort_time &&
        std::chrono::duration<double>(now - *drain_start).count() > options.failure_drain_s) {
      AbortAll(*graph, *shared);
      abort_time = now;
    }
    if (!abort_time) {
      uint64_t p = graph->progress.load();
      if (p != last_progress) {
        last_progress = p;
        last_move = now;
      }
      bool all_waiting = true;
      for (size_t i = 0; i < n; ++i) {
        if (states[i]->done.load()) continue;
        const NodeSlot& s = *graph->slots[i];
        if (!s.waiting_for_input.load() && !s.blocked_on_output.load()) all_waiting = false;
      }
      if (all_waiting &&
          std::chrono::duration<double>(now - last_move).count() > options.deadlock_timeout_s) {
        shared->Fail("", "deadlock: no message moved for " +
                             std::to_string(options.deadlock_timeout_s) + " s" +
                             DescribeWaits(*graph));
        AbortAll(*graph, *shared);
        abort_time = now;
      }
    }
    if (abort_time &&
        std::chrono::duration<double>(now - *abort_time).count() > options.shutdown_grace_s) {
      break;
    }
  }

  for (size_t i = 0; i < n; ++i) {
    if (states[i]->done.load()) {
      threads[i].join();
    } else {
      result.stuck_nodes.push_back(graph->slots[i]->node->name());
      threads[i].detach();
    }
  }
  result.wall_s = std::chrono::duration<double>(Clock::now() - t_start).count();
  {
    std::lock_guard<std::mutex> lock(shared->mutex);
    result.failed_node = shared->failed_node;
    result.error = shared->error;
  }
  result.ok = result.error.empty() && result.stuck_nodes.empty();
  if (!result.stuck_nodes.empty() && result.error.empty()) result.error = "nodes did not stop";

  for (size_t i = 0; i < n; ++i) {
    const Node& node = *graph->slots[i]->node;
    NodeStats st;
    st.name = node.name();
    st.type = node.type();
    for (const auto& in : node.inputs()) {
      MessageQueue::Stats q = in->queue()->stats();
      st.inputs.push_back(PortStats{in->info().name, in->topic(), in->queue()->policy().ToString(),
                                    q.popped, q.dropped, q.high_water});
    }
    for (const auto& out : node.outputs()) {
      st.outputs.push_back(
          PortStats{out->info().name, out->topic_name(), "", out->published(), 0, 0});
    }
    if (states[i]->done.load()) {
      const DurationStats& d = states[i]->durations;
      st.calls = d.count();
      st.total_ms = d.total_ms();
      st.p50_ms = d.Percentile(0.5);
      st.p90_ms = d.Percentile(0.9);
      st.p99_ms = d.Percentile(0.99);
      st.max_ms = d.max_ms();
      st.windows = d.windows();
    }
    result.stats.push_back(std::move(st));
  }
  return result;
}

std::string FormatStats(const RunResult& r) {
  std::ostringstream s;
  s << std::fixed << std::setprecision(2);
  s << "node statistics (" << r.wall_s << " s wall):\n";
  s << "  " << std::left << std::setw(22) << "node" << std::right << std::setw(8) << "in"
    << std::setw(8) << "out" << std::setw(8) << "drops" << std::setw(10) << "p50 ms"
    << std::setw(10) << "p90 ms" << std::setw(10) << "p99 ms" << std::setw(10) << "max ms"
    << "\n";
  for (const auto& n : r.stats) {
    uint64_t in = 0, out = 0, drops = 0;
    for (const auto& p : n.inputs) {
      in += p.messages;
      drops += p.dropped;
    }
    for (const auto& p : n.outputs) out += p.messages;
    s << "  " << std::left << std::setw(22) << n.name << std::right << std::setw(8) << in
      << std::setw(8) << out << std::setw(8) << drops << std::setw(10) << n.p50_ms << std::setw(10)
      << n.p90_ms << std::setw(10) << n.p99_ms << std::setw(10) << n.max_ms << "\n";
  }
  return s.str();
}

nlohmann::json StatsToJson(const RunResult& r) {
  nlohmann::json j;
  j["ok"] = r.ok;
  j["interrupted"] = r.interrupted;
  j["wall_s"] = r.wall_s;
  if (!r.ok) {
    j["failed_node"] = r.failed_node;
    j["error"] = r.error;
    j["stuck_nodes"] = r.stuck_nodes;
  }
  auto ports = [](const std::vector<PortStats>& v, bool input) {
    nlohmann::json a = nlohmann::json::array();
    for (const auto& p : v) {
      nlohmann::json o{{"port", p.port}, {"topic", p.topic}, {"messages", p.messages}};
      if (input) {
        o["policy"] = p.policy;
        o["dropped"] = p.dropped;
        o["high_water"] = p.high_water;
      }
      a.push_back(o);
    }
    return a;
  };
  j["nodes"] = nlohmann::json::array();
  for (const auto& n : r.stats) {
    j["nodes"].push_back({{"name", n.name},
                          {"type", n.type},
                          {"inputs", ports(n.inputs, true)},
                          {"outputs", ports(n.outputs, false)},
                          {"calls", n.calls},
                          {"processing_ms",
                           {{"total", n.total_ms},
                            {"p50", n.p50_ms},
                            {"p90", n.p90_ms},
                            {"p99", n.p99_ms},
                            {"max", n.max_ms}}}});
    if (!n.windows.empty()) {
      nlohmann::json w = nlohmann::json::array();
      for (const auto& x : n.windows)
        w.push_back({{"first_call", x.first_call},
                     {"p50", x.p50_ms},
                     {"p99", x.p99_ms},
                     {"max", x.max_ms}});
      j["nodes"].back()["processing_ms"]["windows"] = std::move(w);
    }
  }
  return j;
}

}  // namespace relume::graph
