// Every node's header tables its parameters exactly as `relume nodes` lists them, default values
// included, so that the header a user reads cannot drift from what the node does; and it names
// every port the node declares.
#include <cctype>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "apps/relume/cli.h"

namespace relume {
namespace {

namespace fs = std::filesystem;

std::string Squeeze(const std::string& s) {
  std::string out;
  for (char c : s) {
    if (std::isspace(static_cast<unsigned char>(c))) {
      if (!out.empty() && out.back() != ' ') out += ' ';
    } else {
      out += c;
    }
  }
  while (!out.empty() && out.back() == ' ') out.pop_back();
  return out;
}

struct Listing {
  std::vector<std::string> params;  // squeezed lines
  std::vector<std::string> ports;   // "name : Type"
};

// `relume nodes`, parsed: per type, its parameter lines and its ports.
std::map<std::string, Listing> RelumeNodes() {
  std::ostringstream captured;
  auto* old = std::cout.rdbuf(captured.rdbuf());
  std::vector<std::string> args = {"relume", "nodes"};
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  const int rc = cli::RelumeMain(static_cast<int>(argv.size()), argv.data());
  std::cout.rdbuf(old);
  EXPECT_EQ(rc, 0);
  std::map<std::string, Listing> out;
  std::istringstream in(captured.str());
  std::string line, type, section;
  while (std::getline(in, line)) {
    if (line.empty()) continue;
    if (line[0] != ' ') {
      type = line.substr(0, line.find(' '));
      out[type];
      continue;
    }
    if (line.rfind("  ", 0) == 0 && line.rfind("    ", 0) != 0) {
      section = Squeeze(line);
      continue;
    }
    const std::string entry = Squeeze(line);
    if (entry.front() == '(') continue;  // "(none ...)"
    if (section == "parameters:") {
      out[type].params.push_back(entry);
    } else {
      const size_t colon = entry.find(" : ");
      const size_t end = entry.find(' ', colon + 3);
      out[type].ports.push_back(entry.substr(0, end));
    }
  }
  return out;
}

// A header's leading comment; its "parameters:" section's entries, with continuation lines (more
// deeply indented) joined to the entry they continue.
struct Header {
  std::string comment;
  std::vector<std::string> params;
  bool has_section = false;
};

Header ReadHeader(const fs::path& path) {
  Header h;
  std::ifstream in(path);
  std::string line;
  bool in_params = false;
  while (std::getline(in, line)) {
    if (line.rfind("#pragma", 0) == 0) continue;
    if (line.rfind("//", 0) != 0) break;
    h.comment += line + "\n";
    const std::string text = line.substr(2);
    if (Squeeze(text) == "parameters:") {
      in_params = h.has_section = true;
      continue;
    }
    if (!in_params) continue;
    const size_t indent = text.find_first_not_of(' ');
    if (indent == std::string::npos || indent < 5) {
      in_params = false;
    } else if (indent == 5) {
      h.params.push_back(Squeeze(text));
    } else if (!h.params.empty()) {
      h.params.back() += " " + Squeeze(text);
    }
  }
  return h;
}

TEST(NodeHeaders, TableEveryParameterAsRelumeNodesListsIt) {
  const auto listing = RelumeNodes();
  ASSERT_GT(listing.size(), 10u);
  for (const auto& [type, l] : listing) {
    if (type.rfind("test_", 0) == 0) continue;  // the tests' own nodes
    const fs::path header = fs::path(RELUME_SOURCE_DIR) / "nodes" / type / (type + ".h");
    ASSERT_TRUE(fs::exists(header)) << type << ": no " << header;
    const Header h = ReadHeader(header);
    EXPECT_EQ(h.has_section, !l.params.empty())
        << header << ": its comment needs a 'parameters:' table exactly when the node has any";
    EXPECT_EQ(h.params, l.params) << header << " against `relume nodes " << type << "`";
    for (const std::string& port : l.ports) {
      EXPECT_NE(Squeeze(h.comment).find(port), std::string::npos)
          << header << ": the comment does not name the port '" << port << "'";
    }
  }
}

}  // namespace
}  // namespace relume

// ---- errors name the parameter that is wrong ----

#include "lib/graph/graph.h"
#include "lib/graph/launch_file.h"

namespace relume {
namespace {

std::string BuildError(const std::string& params, const std::string& type = "illumination_learner",
                       const std::string& name = "learner") {
  const std::string yaml =
      "nodes:\n  - type: " + type + "\n    name: " + name + "\n    params: " + params + "\n";
  try {
    graph::BuildGraph(graph::LoadLaunchString(yaml, "learn.yaml"));
  } catch (const std::exception& e) {
    return e.what();
  }
  return "";
}

TEST(NodeParams, ALearnerErrorNamesTheKeyThatIsWrongAndWhereItIs) {
  // Each is refused by the library (illum::Validate), not by the node: the error must still
  // point at the launch-file key, not at another one.
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"{lambda_initial: 1.5}", "'lambda_initial'"},
      {"{b_max: 0.5}", "'b_max'"},
      {"{b_min: 0}", "'b_min'"},
      {"{eps: 1.0}", "'eps'"},
      {"{search_radius_m: 0.05}", "'b_max'"},  // b_max no longer fits in the radius
      {"{max_normal_angle_deg: 120}", "'max_normal_angle_deg'"},
      {"{learning_rate: -1}", "'learning_rate'"},
      {"{initial_bandwidth_px: 0}", "'initial_bandwidth_px'"},
      {"{change_ratio: -2}", "'change_ratio'"},
  };
  for (const auto& [params, key] : cases) {
    const std::string e = BuildError(params);
    EXPECT_NE(e.find("parameter " + key), std::string::npos) << params << " -> " << e;
    EXPECT_NE(e.find("learn.yaml:"), std::string::npos) << params << " -> " << e;
    EXPECT_NE(e.find("node 'learner'"), std::string::npos) << params << " -> " << e;
  }
  // Valid values build the node; what is left is only that nothing feeds it.
  const std::string ok = BuildError("{lambda_initial: 0.95, b_max: 0.05}");
  EXPECT_EQ(ok.find("parameter"), std::string::npos) << ok;
  EXPECT_NE(ok.find("no node publishes"), std::string::npos) << ok;
}

TEST(NodeParams, ARaycasterErrorNamesTheKeyThatIsWrongAndWhereItIs) {
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"{mesh: room.ply, saturation_edge_px: -1}", "'saturation_edge_px'"},
      {"{mesh: room.ply, saturation_edge_dark: 1.5}", "'saturation_edge_dark'"},
      {"{mesh: room.ply, saturation_edge_dark: .nan}", "'saturation_edge_dark'"},
      {"{mesh: room.ply, depth_edge_px: -2}", "'depth_edge_px'"},
      {"{mesh: room.ply, depth_edge_rel: 0}", "'depth_edge_rel'"},
  };
  for (const auto& [params, key] : cases) {
    const std::string e = BuildError(params, "raycaster", "raycaster");
    EXPECT_NE(e.find("parameter " + key), std::string::npos) << params << " -> " << e;
    EXPECT_NE(e.find("learn.yaml:"), std::string::npos) << params << " -> " << e;
    EXPECT_NE(e.find("node 'raycaster'"), std::string::npos) << params << " -> " << e;
  }
  const std::string ok =
      BuildError("{mesh: room.ply, saturation_edge_px: 0, saturation_edge_dark: 0.3}", "raycaster",
                 "raycaster");
  EXPECT_EQ(ok.find("parameter"), std::string::npos) << ok;
}

}  // namespace
}  // namespace relume
