// Every launch-file error the foundation promises, each checked for a message that names the file,
// the line and the key.
#include "lib/graph/launch_file.h"

#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>

#include "lib/graph/graph.h"

namespace relume::graph {
namespace {

std::string BuildError(const std::string& yaml,
                       const std::map<std::string, std::string>& args = {}) {
  try {
    BuildGraph(LoadLaunchString(yaml, "g.yaml", args));
  } catch (const LaunchError& e) {
    return e.what();
  }
  return "";
}

#define EXPECT_HAS(haystack, needle) \
  EXPECT_NE(std::string(haystack).find(needle), std::string::npos) << "message: " << (haystack)

TEST(LaunchFile, MalformedYamlNamesFileAndLine) {
  std::string e = BuildError("nodes:\n  - type: test_source\n    params: {count: [1, 2}\n");
  EXPECT_HAS(e, "g.yaml:3");
  EXPECT_HAS(e, "malformed YAML");
}

TEST(LaunchFile, UnknownNodeTypeIsNamedWithItsLine) {
  std::string e = BuildError("nodes:\n  - type: test_source\n  - type: warp_drive\n    name: wd\n");
  EXPECT_HAS(e, "g.yaml:3");
  EXPECT_HAS(e, "unknown node type 'warp_drive'");
  EXPECT_HAS(e, "'wd'");
  EXPECT_HAS(e, "test_source");  // the list of known types
}

TEST(LaunchFile, UnknownParameterNamesKeyAndLine) {
  std::string e =
      BuildError("nodes:\n  - type: test_source\n    name: src\n    params:\n      cuont: 3\n");
  EXPECT_HAS(e, "g.yaml:5");
  EXPECT_HAS(e, "unknown parameter 'cuont'");
  EXPECT_HAS(e, "node 'src' (test_source)");
  EXPECT_HAS(e, "count");  // declared ones are listed
}

TEST(LaunchFile, IllTypedParameterNamesKeyAndExpectedType) {
  std::string e = BuildError("nodes:\n  - type: test_source\n    params:\n      count: many\n");
  EXPECT_HAS(e, "g.yaml:4");
  EXPECT_HAS(e, "parameter 'count'");
  EXPECT_HAS(e, "expected an integer");
  EXPECT_HAS(e, "'many'");
  e = BuildError("nodes:\n  - type: test_source\n    params:\n      period_ms: .nan\n");
  EXPECT_HAS(e, "expected a finite number");
  e = BuildError("nodes:\n  - type: test_source\n    params:\n      endless: maybe\n");
  EXPECT_HAS(e, "expected true or false");
}

TEST(LaunchFile, InputWithoutPublisherIsAnError) {
  std::string e = BuildError(
      "nodes:\n  - type: test_source\n  - type: test_sink\n    name: sink\n    remap: {in: "
      "nowhere}\n");
  EXPECT_HAS(e, "g.yaml:5");
  EXPECT_HAS(e, "node 'sink' (test_sink) input 'in'");
  EXPECT_HAS(e, "topic 'nowhere', which no node publishes");
}

TEST(LaunchFile, TopicJoiningDifferentTypesIsAnError) {
  std::string e = BuildError(
      "nodes:\n  - type: test_source\n    name: src\n  - type: test_pose_sink\n    name: poses\n"
      "    remap: {in: out}\n");
  EXPECT_HAS(e, "g.yaml:6");
  EXPECT_HAS(e, "topic 'out'");
  EXPECT_HAS(e, "node 'src' (test_source) output 'out' (ImageMsg)");
  EXPECT_HAS(e, "node 'poses' (test_pose_sink) input 'in' (PoseStamped)");
}

TEST(LaunchFile, UnknownKeysAreRejectedWhereTheyStand) {
  std::string e = BuildError("nodse:\n  - type: test_source\n");
  EXPECT_HAS(e, "g.yaml:1");
  EXPECT_HAS(e, "unknown key 'nodse'");
  e = BuildError("nodes:\n  - type: test_source\n    parms: {}\n");
  EXPECT_HAS(e, "g.yaml:3");
  EXPECT_HAS(e, "unknown key 'parms'");
}

TEST(LaunchFile, QueueCapacityZeroAndBadPolicyAreRejected) {
  std::string e = BuildError(
      "nodes:\n  - type: test_source\n  - type: test_sink\n    remap: {in: out}\n"
      "    queues: {in: {policy: keep_last, capacity: 0}}\n");
  EXPECT_HAS(e, "g.yaml:5");
  EXPECT_HAS(e, "capacity must be at least 1");
  e = BuildError(
      "nodes:\n  - type: test_source\n  - type: test_sink\n    remap: {in: out}\n"
      "    queues: {in: {policy: newest}}\n");
  EXPECT_HAS(e, "policy must be 'keep_last' or 'blocking'");
  e = BuildError(
      "nodes:\n  - type: test_source\n  - type: test_sink\n    remap: {in: out}\n"
      "    queues: {inn: {policy: blocking}}\n");
  EXPECT_HAS(e, "queue for unknown input port 'inn'");
}

TEST(LaunchFile, RemapOfUnknownPortAndDuplicateNames) {
  std::string e = BuildError("nodes:\n  - type: test_source\n    remap: {output: x}\n");
  EXPECT_HAS(e, "g.yaml:3");
  EXPECT_HAS(e, "remap of unknown port 'output'");
  e = BuildError(
      "nodes:\n  - type: test_source\n    name: a\n  - type: test_source\n    name: a\n");
  EXPECT_HAS(e, "g.yaml:5");
  EXPECT_HAS(e, "duplicate node name 'a'");
}

TEST(LaunchFile, ArgumentsDefaultOverrideAndRequire) {
  const std::string yaml =
      "args:\n  n: {default: 3, doc: count}\n  who: {doc: 'needed'}\n"
      "nodes:\n  - type: test_source\n    name: $(arg who)\n    params: {count: $(arg n)}\n";
  std::string e = BuildError(yaml);
  EXPECT_HAS(e, "g.yaml:3");
  EXPECT_HAS(e, "argument 'who' is required");
  LaunchDescription d = LoadLaunchString(yaml, "g.yaml", {{"who", "src"}, {"n", "7"}});
  ASSERT_EQ(d.nodes.size(), 1u);
  EXPECT_EQ(d.nodes[0].name, "src");
  EXPECT_EQ(d.nodes[0].params.at("count").value.Scalar(), "7");
  EXPECT_EQ(d.args.at("n"), "7");
  e = BuildError(yaml, {{"who", "x"}, {"typo", "1"}});
  EXPECT_HAS(e, "unknown argument 'typo'");
  e = BuildError("nodes:\n  - type: test_source\n    params: {count: $(arg nope)}\n");
  EXPECT_HAS(e, "g.yaml:3");
  EXPECT_HAS(e, "no argument 'nope'");
}

TEST(LaunchFile, ModeIsValidatedAndSubstituted) {
  EXPECT_EQ(LoadLaunchString("mode: realtime\nnodes: []\n", "g.yaml").mode, RunMode::kRealtime);
  EXPECT_EQ(LoadLaunchString("args: {m: lockstep}\nmode: $(arg m)\n", "g.yaml").mode,
            RunMode::kLockstep);
  std::string e = BuildError("mode: fast\n");
  EXPECT_HAS(e, "g.yaml:1");
  EXPECT_HAS(e, "'mode' must be 'lockstep' or 'realtime'");
}

TEST(LaunchFile, IncludesResolveRelativePathsPassArgsAndDetectCycles) {
  namespace fs = std::filesystem;
  fs::path dir = fs::temp_directory_path() / "relume_launch_include_test";
  fs::create_directories(dir / "sub");
  std::ofstream(dir / "sub" / "part.yaml")
      << "args:\n  n: {default: 1}\nnodes:\n  - type: test_source\n    name: inner\n"
         "    params: {count: $(arg n)}\n";
  std::ofstream(dir / "top.yaml") << "include:\n  - file: sub/part.yaml\n    args: {n: 4}\n"
                                     "nodes:\n  - type: test_sink\n    remap: {in: out}\n";
  LaunchDescription d = LoadLaunchFile((dir / "top.yaml").string());
  ASSERT_EQ(d.nodes.size(), 2u);
  EXPECT_EQ(d.nodes[0].name, "inner");
  EXPECT_EQ(d.nodes[0].params.at("count").value.Scalar(), "4");
  EXPECT_NO_THROW(BuildGraph(d));

  std::ofstream(dir / "loop.yaml") << "include:\n  - file: loop.yaml\n";
  try {
    LoadLaunchFile((dir / "loop.yaml").string());
    FAIL() << "cycle not detected";
  } catch (const LaunchError& e) {
    EXPECT_HAS(e.what(), "include cycle");
    EXPECT_HAS(e.what(), "loop.yaml:2");
  }
  std::ofstream(dir / "missing.yaml") << "include:\n  - file: nothere.yaml\n";
  try {
    LoadLaunchFile((dir / "missing.yaml").string());
    FAIL() << "missing include not reported";
  } catch (const LaunchError& e) {
    EXPECT_HAS(e.what(), "missing.yaml:2");
    EXPECT_HAS(e.what(), "nothere.yaml");
  }
}

TEST(LaunchFile, MissingFileIsNamed) {
  try {
    LoadLaunchFile("/nonexistent/dir/graph.yaml");
    FAIL();
  } catch (const LaunchError& e) {
    EXPECT_HAS(e.what(), "/nonexistent/dir/graph.yaml");
    EXPECT_HAS(e.what(), "cannot open");
  }
}

TEST(LaunchFile, ArgOverrideWordsMustBeKeyValue) {
  EXPECT_EQ(ParseArgOverrides({"a=1", "b=x=y"}).at("b"), "x=y");
  EXPECT_THROW(ParseArgOverrides({"novalue"}), GraphError);
}

}  // namespace
}  // namespace relume::graph
