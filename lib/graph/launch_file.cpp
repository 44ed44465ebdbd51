#include "lib/graph/launch_file.h"

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

#include <yaml-cpp/yaml.h>

#include "lib/graph/graph_error.h"

namespace relume::graph {
namespace fs = std::filesystem;

namespace {

struct Scope {
  std::string file;
  std::string dir;
  std::map<std::string, std::string> args;
};

SourceLocation At(const Scope& scope, const YAML::Node& node) {
  SourceLocation loc;
  loc.file = scope.file;
  const YAML::Mark m = node.Mark();
  if (m.line >= 0) {
    loc.line = m.line + 1;
    loc.column = m.column + 1;
  }
  return loc;
}

std::string Substitute(const Scope& scope, const YAML::Node& where, const std::string& text) {
  std::string out;
  size_t i = 0;
  while (i < text.size()) {
    size_t start = text.find("$(", i);
    if (start == std::string::npos) {
      out += text.substr(i);
      break;
    }
    out += text.substr(i, start - i);
    size_t end = text.find(')', start);
    if (end == std::string::npos) {
      throw LaunchError(At(scope, where), "unterminated substitution in '" + text + "'");
    }
    std::string body = text.substr(start + 2, end - start - 2);
    std::istringstream words(body);
    std::string verb, operand, extra;
    words >> verb >> operand >> extra;
    if (verb == "arg" && !operand.empty() && extra.empty()) {
      auto it = scope.args.find(operand);
      if (it == scope.args.end()) {
        throw LaunchError(At(scope, where), "$(arg " + operand + "): no argument '" + operand +
                                                "' is declared under 'args'");
      }
      out += it->second;
    } else if (verb == "dirname" && operand.empty()) {
      out += scope.dir;
    } else if (verb == "env" && !operand.empty() && extra.empty()) {
      const char* v = std::getenv(operand.c_str());
      if (!v) {
        throw LaunchError(At(scope, where),
                          "$(env " + operand + "): environment variable is not set");
      }
      out += v;
    } else {
      throw LaunchError(At(scope, where),
                        "unknown substitution '$(" + body +
                            ")'; expected $(arg NAME), $(dirname) or $(env NAME)");
    }
    i = end + 1;
  }
  return out;
}

// Copies node with every scalar substituted. Marks are lost in the copy, so callers keep the
// original node for locations.
YAML::Node SubstituteTree(const Scope& scope, const YAML::Node& node) {
  if (node.IsScalar()) return YAML::Node(Substitute(scope, node, node.Scalar()));
  if (node.IsSequence()) {
    YAML::Node out(YAML::NodeType::Sequence);
    for (const auto& item : node) out.push_back(SubstituteTree(scope, item));
    return out;
  }
  if (node.IsMap()) {
    YAML::Node out(YAML::NodeType::Map);
    for (const auto& kv : node) out[kv.first.Scalar()] = SubstituteTree(scope, kv.second);
    return out;
  }
  return node;
}

void CheckKeys(const Scope& scope, const YAML::Node& map, const std::set<std::string>& allowed,
               const std::string& what) {
  for (const auto& kv : map) {
    const std::string key = kv.first.Scalar();
    if (!allowed.count(key)) {
      std::string list;
      for (const auto& a : allowed) list += (list.empty() ? "" : ", ") + a;
      throw LaunchError(At(scope, kv.first),
                        "unknown key '" + key + "' in " + what + "; expected one of: " + list);
    }
  }
}

void RequireMap(const Scope& scope, const YAML::Node& node, const std::string& what) {
  if (!node.IsMap()) throw LaunchError(At(scope, node), what + " must be a map");
}

std::string ScalarOf(const Scope& scope, const YAML::Node& node, const std::string& what) {
  if (!node.IsScalar()) throw LaunchError(At(scope, node), what + " must be a single value");
  return Substitute(scope, node, node.Scalar());
}

YAML::Node Parse(const std::string& text, const std::string& name) {
  try {
    return YAML::Load(text);
  } catch (const YAML::ParserException& e) {
    SourceLocation loc{name, e.mark.line + 1, e.mark.column + 1};
    throw LaunchError(loc, "malformed YAML: " + e.msg);
  }
}

class Loader {
 public:
  LaunchDescription Run(const std::string& text, const std::string& name, const std::string& dir,
                        const std::map<std::string, std::string>& cli_args) {
    LaunchDescription out;
    out.file = name;
    Load(text, name, dir, cli_args, /*top=*/true, SourceLocation{}, &out);
    return out;
  }

 private:
  void Load(const std::string& text, const std::string& name, const std::string& dir,
            const std::map<std::string, std::string>& given_args, bool top,
            const SourceLocation& included_from, LaunchDescription* out) {
    if (stack_.count(name)) {
      throw LaunchError(included_from, "include cycle: '" + name + "' includes itself");
    }
    stack_.insert(name);
    YAML::Node root = Parse(text, name);
    Scope scope{name, dir, {}};
    if (!root.IsDefined() || root.IsNull()) {
      throw LaunchError(SourceLocation{name, 1, 1}, "launch file is empty");
    }
    RequireMap(scope, root, "a launch file");
    CheckKeys(scope, root, {"mode", "serial", "args", "include", "nodes"}, "the launch file");

    ResolveArgs(scope, root["args"], given_args, top, included_from, &scope.args);
    if (top) out->args = scope.args;

    if (top && root["mode"]) {
      const std::string mode = ScalarOf(scope, root["mode"], "'mode'");
      if (mode == "lockstep") {
        out->mode = RunMode::kLockstep;
      } else if (mode == "realtime") {
        out->mode = RunMode::kRealtime;
      } else {
        throw LaunchError(At(scope, root["mode"]),
                          "'mode' must be 'lockstep' or 'realtime', got '" + mode + "'");
      }
    }

    if (top && root["serial"]) {
      const std::string serial = ScalarOf(scope, root["serial"], "'serial'");
      if (serial == "true") {
        out->serial = true;
      } else if (serial != "false") {
        throw LaunchError(At(scope, root["serial"]),
                          "'serial' must be true or false, got '" + serial + "'");
      }
      if (out->serial && out->mode != RunMode::kLockstep) {
        throw LaunchError(At(scope, root["serial"]),
                          "'serial: true' needs 'mode: lockstep' (a realtime graph must overlap "
                          "its nodes)");
      }
    }

    if (const YAML::Node inc = root["include"]) {
      if (!inc.IsSequence()) throw LaunchError(At(scope, inc), "'include' must be a list");
      for (const auto& entry : inc) LoadInclude(scope, entry, out);
    }

    if (const YAML::Node nodes = root["nodes"]) {
      if (!nodes.IsSequence()) throw LaunchError(At(scope, nodes), "'nodes' must be a list");
      for (const auto& entry : nodes) out->nodes.push_back(ParseNode(scope, entry, out));
    }
    stack_.erase(name);
  }

  void ResolveArgs(const Scope& scope, const YAML::Node& decl,
                   const std::map<std::string, std::string>& given, bool top,
                   const SourceLocation& included_from, std::map<std::string, std::string>* out) {
    std::set<std::string> declared;
    if (decl) {
      RequireMap(scope, decl, "'args'");
      for (const auto& kv : decl) {
        const std::string key = kv.first.Scalar();
        declared.insert(key);
        std::optional<std::string> def;
        if (kv.second.IsMap()) {
          CheckKeys(scope, kv.second, {"default", "doc"}, "argument '" + key + "'");
          if (kv.second["default"]) def = ScalarOf(scope, kv.second["default"], "a default");
        } else if (kv.second.IsScalar()) {
          def = Substitute(scope, kv.second, kv.second.Scalar());
        } else if (!kv.second.IsNull()) {
          throw LaunchError(At(scope, kv.second),
                            "argument '" + key + "' must be a value or {default, doc}");
        }
        auto it = given.find(key);
        if (it != given.end()) {
          (*out)[key] = it->second;
        } else if (def) {
          (*out)[key] = *def;
        } else {
          std::string doc = kv.second.IsMap() && kv.second["doc"] ? kv.second["doc"].Scalar() : "";
          throw LaunchError(top ? At(scope, kv.first) : included_from,
                            "argument '" + key + "' is required and has no default" +
                                (doc.empty() ? "" : " (" + doc + ")") +
                                (top ? "; pass " + key + "=VALUE" : ""));
        }
      }
    }
    for (const auto& [key, value] : given) {
      if (!declared.count(key)) {
        std::string list;
        for (const auto& d : declared) list += (list.empty() ? "" : ", ") + d;
        SourceLocation loc = top ? SourceLocation{scope.file, 0, 0} : included_from;
        throw LaunchError(loc, "unknown argument '" + key + "'" +
                                   (top ? " on the command line" : " passed to include") +
                                   "; declared: " + (list.empty() ? "(none)" : list));
      }
    }
  }

  void LoadInclude(const Scope& scope, const YAML::Node& entry, LaunchDescription* out) {
    RequireMap(scope, entry, "an include entry");
    CheckKeys(scope, entry, {"file", "args"}, "an include entry");
    if (!entry["file"]) throw LaunchError(At(scope, entry), "include entry needs 'file'");
    std::string file = ScalarOf(scope, entry["file"], "'file'");
    fs::path path = fs::path(file).is_absolute() ? fs::path(file) : fs::path(scope.dir) / file;
    std::ifstream in(path);
    if (!in) {
      throw LaunchError(At(scope, entry["file"]),
                        "cannot open included file '" + path.string() + "'");
    }
    std::stringstream text;
    text << in.rdbuf();
    std::map<std::string, std::string> args;
    if (const YAML::Node a = entry["args"]) {
      RequireMap(scope, a, "include 'args'");
      for (const auto& kv : a) args[kv.first.Scalar()] = ScalarOf(scope, kv.second, "an argument");
    }
    Load(text.str(), path.string(), path.parent_path().string(), args, false, At(scope, entry),
         out);
  }

  NodeEntry ParseNode(const Scope& scope, const YAML::Node& entry, LaunchDescription* out) {
    RequireMap(scope, entry, "a node entry");
    CheckKeys(scope, entry, {"type", "name", "params", "remap", "queues"}, "a node entry");
    NodeEntry n;
    n.where = At(scope, entry);
    if (!entry["type"]) throw LaunchError(n.where, "node entry needs 'type'");
    n.type = ScalarOf(scope, entry["type"], "'type'");
    n.name = entry["name"] ? ScalarOf(scope, entry["name"], "'name'") : n.type;
    for (const auto& other : out->nodes) {
      if (other.name == n.name) {
        throw LaunchError(
            entry["name"] ? At(scope, entry["name"]) : n.where,
            "duplicate node name '" + n.name + "' (first at " + other.where.ToString() + ")");
      }
    }
    if (const YAML::Node p = entry["params"]) {
      if (!p.IsNull()) {
        RequireMap(scope, p, "'params'");
        for (const auto& kv : p) {
          n.params[kv.first.Scalar()] =
              ParamSetting{SubstituteTree(scope, kv.second), At(scope, kv.second)};
        }
      }
    }
    if (const YAML::Node r = entry["remap"]) {
      RequireMap(scope, r, "'remap'");
      for (const auto& kv : r) {
        n.remap[kv.first.Scalar()] =
            RemapEntry{ScalarOf(scope, kv.second, "a topic"), At(scope, kv.first)};
      }
    }
    if (const YAML::Node q = entry["queues"]) {
      RequireMap(scope, q, "'queues'");
      for (const auto& kv : q) {
        n.queues[kv.first.Scalar()] = ParseQueue(scope, kv.first.Scalar(), kv.second);
      }
    }
    return n;
  }

  QueueOverride ParseQueue(const Scope& scope, const std::string& port, const YAML::Node& q) {
    RequireMap(scope, q, "queue of '" + port + "'");
    CheckKeys(scope, q, {"policy", "capacity"}, "queue of '" + port + "'");
    std::string policy = q["policy"] ? ScalarOf(scope, q["policy"], "'policy'") : "keep_last";
    int64_t capacity = 4;
    if (q["capacity"]) {
      ParamSetting s{SubstituteTree(scope, q["capacity"]), At(scope, q["capacity"])};
      capacity = ParseParam<int64_t>(s, "queue of '" + port + "'", "capacity");
      if (capacity < 1) {
        throw LaunchError(s.where, "queue of '" + port + "': capacity must be at least 1, got " +
                                       std::to_string(capacity));
      }
    }
    SourceLocation where = At(scope, q);
    if (policy == "keep_last") return {QueuePolicy::KeepLast(capacity), where};
    if (policy == "blocking") return {QueuePolicy::Blocking(capacity), where};
    throw LaunchError(
        At(scope, q["policy"]),
        "queue of '" + port + "': policy must be 'keep_last' or 'blocking', got '" + policy + "'");
  }

  std::set<std::string> stack_;
};

}  // namespace

LaunchDescription LoadLaunchString(const std::string& text, const std::string& name,
                                   const std::map<std::string, std::string>& cli_args,
                                   const std::string& dir) {
  return Loader().Run(text, name, dir, cli_args);
}

LaunchDescription LoadLaunchFile(const std::string& path,
                                 const std::map<std::string, std::string>& cli_args) {
  std::ifstream in(path);
  if (!in) throw LaunchError(SourceLocation{path, 0, 0}, "cannot open launch file");
  std::stringstream text;
  text << in.rdbuf();
  std::string dir = fs::path(path).parent_path().string();
  if (dir.empty()) dir = ".";
  return LoadLaunchString(text.str(), path, cli_args, dir);
}

std::map<std::string, std::string> ParseArgOverrides(const std::vector<std::string>& words) {
  std::map<std::string, std::string> out;
  for (const auto& w : words) {
    size_t eq = w.find('=');
    if (eq == std::string::npos || eq == 0) {
      throw GraphError("argument '" + w + "' is not of the form key=value");
    }
    out[w.substr(0, eq)] = w.substr(eq + 1);
  }
  return out;
}

}  // namespace relume::graph
