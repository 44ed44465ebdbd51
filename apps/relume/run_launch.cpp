#include "apps/relume/run_launch.h"

#include <atomic>
#include <csignal>
#include <cstdio>
#include <fstream>
#include <iostream>

#include <nlohmann/json.hpp>

#include "lib/graph/executor.h"
#include "lib/graph/graph.h"
#include "lib/graph/launch_file.h"

namespace relume::cli {
namespace {

std::atomic<int> g_interrupts{0};

extern "C" void OnInterrupt(int) {
  g_interrupts.fetch_add(1);
}

}  // namespace

static int RunLaunchFrom(const std::string& launch_path, const std::string* text,
                         const std::vector<std::string>& overrides, const std::string& stats_path,
                         double deadlock_timeout_s, bool quiet);

int RunLaunch(const std::string& launch_path, const std::vector<std::string>& overrides,
              const std::string& stats_path, double deadlock_timeout_s, bool quiet) {
  return RunLaunchFrom(launch_path, nullptr, overrides, stats_path, deadlock_timeout_s, quiet);
}

int RunLaunchText(const std::string& text, const std::string& name,
                  const std::vector<std::string>& overrides, const std::string& stats_path,
                  double deadlock_timeout_s, bool quiet) {
  return RunLaunchFrom(name, &text, overrides, stats_path, deadlock_timeout_s, quiet);
}

static int RunLaunchFrom(const std::string& launch_path, const std::string* text,
                         const std::vector<std::string>& overrides, const std::string& stats_path,
                         double deadlock_timeout_s, bool quiet) {
  std::shared_ptr<graph::Graph> graph;
  try {
    auto args = graph::ParseArgOverrides(overrides);
    graph::LaunchDescription launch = text ? graph::LoadLaunchString(*text, launch_path, args)
                                           : graph::LoadLaunchFile(launch_path, args);
    graph = graph::BuildGraph(launch);
  } catch (const std::exception& e) {
    std::cerr << "relume: error: " << e.what() << "\n";
    return 2;
  }
  if (!quiet) {
    std::cerr << "relume: running " << launch_path << " (" << graph->slots.size() << " nodes, "
              << graph::ToString(graph->mode) << ")\n";
    for (const auto& l : graph->left_out) {
      std::cerr << "relume: " << l.node << " left out: it would forward '" << l.from_topic
                << "' to '" << l.to_topic << "' unchanged, so its readers read '" << l.from_topic
                << "'\n";
    }
  }
  g_interrupts.store(0);
  // SIGTERM too: systemd, docker stop and roslaunch stop a process with it, and a graph killed on
  // the spot loses the frames it had accepted and leaves its DDS segments in /dev/shm.
  auto previous = std::signal(SIGINT, OnInterrupt);
  auto previous_term = std::signal(SIGTERM, OnInterrupt);
  graph::RunOptions options;
  options.deadlock_timeout_s = deadlock_timeout_s;
  options.interrupts = &g_interrupts;
  graph::RunResult result = graph::RunGraph(graph, options);
  std::signal(SIGINT, previous);
  std::signal(SIGTERM, previous_term);

  if (!quiet) std::cerr << graph::FormatStats(result);
  if (!stats_path.empty()) {
    std::ofstream out(stats_path);
    if (!out) {
      std::cerr << "relume: error: cannot write statistics to '" << stats_path << "'\n";
    } else {
      out << graph::StatsToJson(result).dump(2) << "\n";
      if (!quiet) std::cerr << "relume: statistics written to " << stats_path << "\n";
    }
  }
  if (!result.ok) {
    std::cerr << "relume: error: "
              << (result.failed_node.empty() ? std::string("graph")
                                             : "node '" + result.failed_node + "'")
              << ": " << result.error << "\n";
    if (!result.stuck_nodes.empty()) {
      std::cerr << "relume: these nodes did not stop within the grace period:";
      for (const auto& n : result.stuck_nodes) std::cerr << " " << n;
      std::cerr << "\n";
      std::cerr.flush();
      std::fflush(stdout);
      // Their threads cannot be joined; leave without running static destructors under them.
      std::_Exit(1);
    }
    return g_interrupts.load() >= 2 ? 130 : 1;
  }
  return 0;
}

}  // namespace relume::cli
