#pragma once
// Launch files: YAML graphs that name nodes, set their parameters and wire their ports.
//
//   mode: lockstep                 # or realtime; may be $(arg mode)
//   serial: false                  # true (lockstep only): one node's code runs at a time
//   args:                          # overridable on the command line as key=value
//     dataset: {default: data/default, doc: "TUM-layout folder"}
//     out: /tmp/relume             # shorthand for {default: /tmp/relume}
//     device: {doc: "no default: the argument is required"}
//   include:
//     - file: sensors.yaml         # relative to this file
//       args: {device: $(arg device)}
//   nodes:
//     - type: dataset_replay
//       name: replay               # unique in the whole graph; defaults to the type
//       params: {path: $(arg dataset), stride: 2}
//       remap: {frame: camera/rgbd}                  # port -> topic; default topic = port name
//       queues: {frame: {policy: keep_last, capacity: 2}}   # per input port
//
// Substitutions inside any scalar: $(arg NAME), $(dirname) (this file's folder), $(env NAME).
// Every error is a LaunchError naming the file, the line and the key.

#include <map>
#include <optional>
#include <string>
#include <vector>

#include "lib/graph/node.h"
#include "lib/graph/queue_policy.h"
#include "lib/graph/source_location.h"

namespace relume::graph {

struct RemapEntry {
  std::string topic;
  SourceLocation where;
};

struct QueueOverride {
  QueuePolicy policy;
  SourceLocation where;
};

struct NodeEntry {
  std::string type;
  std::string name;
  SourceLocation where;
  std::map<std::string, ParamSetting> params;
  std::map<std::string, RemapEntry> remap;
  std::map<std::string, QueueOverride> queues;
};

struct LaunchDescription {
  std::string file;
  RunMode mode = RunMode::kLockstep;
  // One node's code at a time, each with the whole machine to itself: what each costs is then
  // measured alone, as a benchmark would, instead of sharing the cores with the rest of the
  // graph. Results are those of the same graph without it (lockstep is deterministic either way).
  bool serial = false;
  std::vector<NodeEntry> nodes;
  std::map<std::string, std::string> args;  // resolved values of the top file's args
};

// Reads a launch file. cli_args are key=value overrides of the top file's args; an unknown key
// is an error.
LaunchDescription LoadLaunchFile(const std::string& path,
                                 const std::map<std::string, std::string>& cli_args = {});
// The same from text, for tests and embedded graphs; `name` stands in for the file name and
// `dir` for $(dirname) and relative includes.
LaunchDescription LoadLaunchString(const std::string& text, const std::string& name,
                                   const std::map<std::string, std::string>& cli_args = {},
                                   const std::string& dir = ".");

// Splits "key=value" command-line words; a word without '=' is an error.
std::map<std::string, std::string> ParseArgOverrides(const std::vector<std::string>& words);

}  // namespace relume::graph
