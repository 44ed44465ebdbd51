// The relume CLI, run in-process: exit codes and messages a user sees.
#include "apps/relume/cli.h"

#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

namespace relume::cli {
namespace {

namespace fs = std::filesystem;

int RunCli(std::vector<std::string> words, std::string* err = nullptr, std::string* out = nullptr) {
  std::vector<char*> argv;
  words.insert(words.begin(), "relume");
  for (auto& w : words) argv.push_back(w.data());
  testing::internal::CaptureStderr();
  testing::internal::CaptureStdout();
  int rc = RelumeMain(static_cast<int>(argv.size()), argv.data());
  std::string e = testing::internal::GetCapturedStderr();
  std::string o = testing::internal::GetCapturedStdout();
  if (err) *err = e;
  if (out) *out = o;
  return rc;
}

fs::path Write(const std::string& name, const std::string& text) {
  fs::path dir = fs::temp_directory_path() / "relume_cli_test";
  fs::create_directories(dir);
  std::ofstream(dir / name) << text;
  return dir / name;
}

TEST(Cli, RunsAGraphAndWritesStatistics) {
  fs::path launch =
      Write("ok.yaml",
            "args: {n: 4}\nnodes:\n  - {type: test_source, name: src, params: {count: $(arg n)}}\n"
            "  - {type: test_sink, name: sink, remap: {in: out}}\n");
  fs::path stats = launch.parent_path() / "stats.json";
  fs::remove(stats);
  std::string err;
  ASSERT_EQ(RunCli({"run", launch.string(), "n=9", "--stats", stats.string()}, &err), 0) << err;
  std::ifstream in(stats);
  ASSERT_TRUE(in) << "no statistics file";
  nlohmann::json j = nlohmann::json::parse(in);
  EXPECT_EQ(j["nodes"][1]["inputs"][0]["messages"], 9);
  EXPECT_NE(err.find("sink"), std::string::npos) << "statistics table missing: " << err;
}

TEST(Cli, ThrowingNodeExitsNonZeroNamingTheNode) {
  fs::path launch = Write("fail.yaml",
                          "nodes:\n  - {type: test_source, name: src, params: {endless: true}}\n"
                          "  - {type: test_relay, name: broken_relay, params: {throw_at: 2}, "
                          "remap: {in: out, out: o1}}\n");
  std::string err;
  EXPECT_EQ(RunCli({"run", launch.string(), "--stats", ""}, &err), 1);
  EXPECT_NE(err.find("node 'broken_relay'"), std::string::npos) << err;
  EXPECT_NE(err.find("injected failure"), std::string::npos) << err;
}

TEST(Cli, BadLaunchFileExitsTwoWithLocation) {
  fs::path launch = Write("bad.yaml", "nodes:\n  - type: no_such_node\n");
  std::string err;
  EXPECT_EQ(RunCli({"run", launch.string(), "--stats", ""}, &err), 2);
  EXPECT_NE(err.find("bad.yaml:2"), std::string::npos) << err;
  EXPECT_NE(err.find("unknown node type 'no_such_node'"), std::string::npos) << err;
  EXPECT_EQ(RunCli({"run", launch.string(), "oops", "--stats", ""}, &err), 2);
  EXPECT_NE(err.find("key=value"), std::string::npos) << err;
}

TEST(Cli, NodesListsPortsAndParametersFromDeclarations) {
  std::string out;
  ASSERT_EQ(RunCli({"nodes"}, nullptr, &out), 0);
  EXPECT_NE(out.find("test_pattern_camera"), std::string::npos);
  EXPECT_NE(out.find("frame : RgbdFrame"), std::string::npos) << out;
  EXPECT_NE(out.find("width : int = 640 [px]"), std::string::npos) << out;
  ASSERT_EQ(RunCli({"nodes", "test_relay"}, nullptr, &out), 0);
  EXPECT_NE(out.find("in : ImageMsg"), std::string::npos) << out;
  EXPECT_EQ(RunCli({"nodes", "nonexistent"}), 2);
}

TEST(Cli, HelpOnEachSubcommand) {
  std::string out;
  EXPECT_EQ(RunCli({"--help"}, nullptr, &out), 0);
  EXPECT_NE(out.find("run"), std::string::npos);
  EXPECT_EQ(RunCli({"run", "--help"}, nullptr, &out), 0);
  EXPECT_NE(out.find("key=value"), std::string::npos) << out;
  EXPECT_EQ(RunCli({"nodes", "--help"}, nullptr, &out), 0);
  EXPECT_EQ(RunCli({}), 2);
}

}  // namespace
}  // namespace relume::cli
