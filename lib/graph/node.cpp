#include "lib/graph/node.h"

#include <thread>

namespace relume::graph {

const char* ToString(RunMode mode) {
  return mode == RunMode::kLockstep ? "lockstep" : "realtime";
}

Node::Node(const NodeConfig& config) : config_(config) {}

std::string Node::Context() const {
  return "node '" + name() + "' (" + type() + ")";
}

std::vector<std::string> Node::UnusedParams() const {
  std::vector<std::string> out;
  for (const auto& [key, setting] : config_.params) {
    if (!used_params_.count(key)) out.push_back(key);
  }
  return out;
}

bool Node::SleepUntil(std::chrono::steady_clock::time_point t) const {
  // Short slices keep a stop request's latency well under the executor's one-second budget.
  constexpr auto kSlice = std::chrono::milliseconds(20);
  while (std::chrono::steady_clock::now() < t) {
    if (StopRequested()) return false;
    std::this_thread::sleep_for(std::min<std::chrono::steady_clock::duration>(
        kSlice, t - std::chrono::steady_clock::now()));
  }
  return !StopRequested();
}

void Node::ThrowParamError(const std::string& key, const std::string& what) const {
  auto it = config_.params.find(key);
  const SourceLocation& where = it != config_.params.end() ? it->second.where : config_.where;
  throw LaunchError(where, Context() + ": parameter '" + key + "': " + what);
}

void Node::AddSpec(const std::string& key, ParamType type, std::string default_text, bool required,
                   const std::string& unit, const std::string& description) {
  for (const auto& s : param_specs_) {
    if (s.name == key) throw GraphError(Context() + ": parameter '" + key + "' declared twice");
  }
  param_specs_.push_back(
      ParamSpec{key, type, std::move(default_text), required, unit, description});
}

void Node::CheckNewPort(const std::string& port) const {
  for (const auto& p : inputs_) {
    if (p->info().name == port)
      throw GraphError(Context() + ": port '" + port + "' declared twice");
  }
  for (const auto& p : outputs_) {
    if (p->info().name == port)
      throw GraphError(Context() + ": port '" + port + "' declared twice");
  }
}

}  // namespace relume::graph
