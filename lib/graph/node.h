#pragma once
// Node: the unit of a relume graph, in the manner of an rclcpp component or a Drake LeafSystem.
//
// A node declares everything in its constructor, and nothing else happens there:
//   - parameters, with DeclareParam (typed, with default, unit and description);
//   - input ports, with DeclareInput<T>(name, callback), each fed by its own MessageQueue;
//   - output ports, with DeclareOutput<T>(name).
// Side effects (opening a device or a file) belong in Start(). The same constructor, run with
// NodeConfig::describe_only, produces the listing of `relume nodes`.
//
// Execution (Executor): each node runs on its own thread.
//   - A node without inputs is a source: Tick() is called until it returns false (end of stream)
//     or the graph stops.
//   - A node with inputs has its callbacks called one message at a time, never concurrently.
//     In lockstep mode the next message is the one with the smallest stamp once every open input
//     has one queued (ties go to the earlier-declared port): a deterministic merge. In realtime
//     mode it is the earliest-stamped message already queued.
//   - When every input has closed and drained, OnEndOfStream() runs, then the outputs close.
// Lockstep contract: a node emits one message per output for each trigger it consumes, even if
// only to say "lost" or "skipped", so that downstream merges never wait forever.
// An exception from any hook stops the whole graph; the run fails with the node's name.

#include <atomic>
#include <chrono>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "lib/graph/graph_error.h"
#include "lib/graph/param.h"
#include "lib/graph/port.h"

namespace relume::graph {

enum class RunMode { kRealtime, kLockstep };
const char* ToString(RunMode mode);

struct NodeConfig {
  std::string type;
  std::string name;
  std::map<std::string, ParamSetting> params;
  SourceLocation where;  // the node's entry in the launch file
  RunMode mode = RunMode::kLockstep;
  bool describe_only = false;  // built only to list its ports and parameters
};

class Node {
 public:
  explicit Node(const NodeConfig& config);
  virtual ~Node() = default;
  Node(const Node&) = delete;
  Node& operator=(const Node&) = delete;

  const std::string& name() const { return config_.name; }
  const std::string& type() const { return config_.type; }
  RunMode mode() const { return config_.mode; }
  const NodeConfig& config() const { return config_; }
  // "node 'name' (type)", the prefix of every message about this node.
  std::string Context() const;

  virtual void Start() {}
  virtual bool Tick() { return false; }
  virtual void OnEndOfStream() {}

  const std::vector<std::unique_ptr<InputPortBase>>& inputs() const { return inputs_; }
  const std::vector<std::unique_ptr<OutputPortBase>>& outputs() const { return outputs_; }
  const std::vector<ParamSpec>& param_specs() const { return param_specs_; }
  bool is_source() const { return inputs_.empty(); }
  // Launch-file keys no DeclareParam asked for: each is an error.
  std::vector<std::string> UnusedParams() const;
  // Set where the node, as configured, only publishes each message of one input on one output,
  // unchanged: BuildGraph may then leave it out (graph.h).
  struct Forwarding {
    std::string input, output;
  };
  const std::optional<Forwarding>& forwarding() const { return forwarding_; }

  // Set by the executor. Sources poll StopRequested() between frames; long loops may too.
  void AttachStopFlags(const std::atomic<bool>* stop_sources, const std::atomic<bool>* abort) {
    stop_sources_ = stop_sources;
    abort_ = abort;
  }
  bool StopRequested() const {
    return (stop_sources_ && stop_sources_->load()) || (abort_ && abort_->load());
  }
  // Sleeps until t, waking early (returning false) when the graph stops.
  bool SleepUntil(std::chrono::steady_clock::time_point t) const;

 protected:
  template <class T>
  T DeclareParam(const std::string& key, const T& default_value, const std::string& unit,
                 const std::string& description) {
    AddSpec(key, ParamTypeOf<T>(), FormatParam(default_value), false, unit, description);
    auto it = config_.params.find(key);
    if (it == config_.params.end()) return default_value;
    used_params_.insert(key);
    return ParseParam<T>(it->second, Context(), key);
  }

  template <class T>
  T DeclareRequiredParam(const std::string& key, const std::string& unit,
                         const std::string& description) {
    AddSpec(key, ParamTypeOf<T>(), "", true, unit, description);
    auto it = config_.params.find(key);
    if (it == config_.params.end()) {
      if (config_.describe_only) return T{};
      throw LaunchError(config_.where, Context() + ": missing required parameter '" + key + "' (" +
                                           description + ")");
    }
    used_params_.insert(key);
    return ParseParam<T>(it->second, Context(), key);
  }

  // A node that only forwards `input` to `output` unchanged says so, after declaring both.
  void DeclareForwarding(const std::string& input, const std::string& output) {
    forwarding_ = Forwarding{input, output};
  }

  // Throws a LaunchError at the parameter's location (or the node's, if defaulted).
  [[noreturn]] void ThrowParamError(const std::string& key, const std::string& what) const;

  template <class T, class F>
  InputPort<T>& DeclareInput(const std::string& port, F&& callback, const std::string& description,
                             QueuePolicy default_policy = QueuePolicy::KeepLast(4)) {
    CheckNewPort(port);
    auto p =
        std::make_unique<InputPort<T>>(PortInfo{port, typeid(T), T::kTypeName, description},
                                       default_policy, typename InputPort<T>::Callback(callback));
    auto& ref = *p;
    inputs_.push_back(std::move(p));
    return ref;
  }

  template <class T>
  OutputPort<T>& DeclareOutput(const std::string& port, const std::string& description) {
    CheckNewPort(port);
    auto p = std::make_unique<OutputPort<T>>(PortInfo{port, typeid(T), T::kTypeName, description});
    auto& ref = *p;
    outputs_.push_back(std::move(p));
    return ref;
  }

 private:
  void AddSpec(const std::string& key, ParamType type, std::string default_text, bool required,
               const std::string& unit, const std::string& description);
  void CheckNewPort(const std::string& port) const;

  NodeConfig config_;
  std::optional<Forwarding> forwarding_;
  std::vector<ParamSpec> param_specs_;
  std::set<std::string> used_params_;
  std::vector<std::unique_ptr<InputPortBase>> inputs_;
  std::vector<std::unique_ptr<OutputPortBase>> outputs_;
  const std::atomic<bool>* stop_sources_ = nullptr;
  const std::atomic<bool>* abort_ = nullptr;
};

}  // namespace relume::graph
