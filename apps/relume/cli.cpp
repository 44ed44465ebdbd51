#include "apps/relume/cli.h"

#include <atomic>
#include <csignal>
#include <cstdio>
#include <fstream>
#include <iostream>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "lib/graph/executor.h"
#include "lib/graph/graph.h"
#include "lib/graph/launch_file.h"
#include "lib/graph/node_registry.h"

namespace relume::cli {

namespace {

std::atomic<int> g_interrupts{0};

extern "C" void OnSigint(int) { g_interrupts.fetch_add(1); }

int RunCommand(const std::string& launch_path, const std::vector<std::string>& overrides,
               const std::string& stats_path, double deadlock_timeout_s, bool quiet) {
  std::shared_ptr<graph::Graph> graph;
  try {
    auto args = graph::ParseArgOverrides(overrides);
    graph::LaunchDescription launch = graph::LoadLaunchFile(launch_path, args);
    graph = graph::BuildGraph(launch);
  } catch (const std::exception& e) {
    std::cerr << "relume: error: " << e.what() << "\n";
    return 2;
  }
  if (!quiet) {
    std::cerr << "relume: running " << launch_path << " (" << graph->slots.size() << " nodes, "
              << graph::ToString(graph->mode) << ")\n";
  }
  g_interrupts.store(0);
  auto previous = std::signal(SIGINT, OnSigint);
  graph::RunOptions options;
  options.deadlock_timeout_s = deadlock_timeout_s;
  options.interrupts = &g_interrupts;
  graph::RunResult result = graph::RunGraph(graph, options);
  std::signal(SIGINT, previous);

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

}  // namespace

int RelumeMain(int argc, char** argv) {
  CLI::App app{"relume: online illumination learning and AR rendering, as a node graph"};
  app.require_subcommand(1);

  auto* run = app.add_subcommand("run", "Run a launch file until its sources end (or SIGINT)");
  std::string launch_path;
  std::vector<std::string> overrides;
  std::string stats_path = "relume_stats.json";
  double deadlock_timeout_s = 10.0;
  bool quiet = false;
  run->add_option("launch", launch_path, "launch file (YAML)")->required();
  run->add_option("args", overrides, "launch arguments as key=value");
  run->add_option("--stats", stats_path, "where to write per-node statistics as JSON ('' = none)")
      ->capture_default_str();
  run->add_option("--deadlock-timeout", deadlock_timeout_s,
                  "seconds without any message moving, all nodes waiting, before failing")
      ->capture_default_str();
  run->add_flag("-q,--quiet", quiet, "print only errors");

  auto* nodes = app.add_subcommand("nodes", "List every registered node type with its ports and "
                                            "parameters");
  std::string only_type;
  nodes->add_option("type", only_type, "show only this node type");

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    int code = app.exit(e);
    return code == 0 ? 0 : 2;
  }

  if (*run) return RunCommand(launch_path, overrides, stats_path, deadlock_timeout_s, quiet);
  if (*nodes) {
    const auto& registry = graph::NodeRegistry::Global();
    if (!only_type.empty()) {
      const auto* info = registry.Find(only_type);
      if (!info) {
        std::cerr << "relume: error: unknown node type '" << only_type << "'\n";
        return 2;
      }
      std::cout << graph::DescribeNodeType(*info);
      return 0;
    }
    for (const auto* info : registry.All()) std::cout << graph::DescribeNodeType(*info) << "\n";
    return 0;
  }
  return 2;
}

}  // namespace relume::cli
