#include "lib/graph/executor.h"

#include <atomic>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <set>
#include <string>
#include <thread>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "lib/graph/graph.h"
#include "lib/graph/launch_file.h"
#include "tests/graph/test_nodes.h"

namespace relume::graph {
namespace {

using test::TestLog;

RunResult RunYaml(const std::string& yaml, RunOptions options = {}) {
  return RunGraph(BuildGraph(LoadLaunchString(yaml, "g.yaml")), options);
}

class ExecutorTest : public ::testing::Test {
 protected:
  void SetUp() override { TestLog::Get().Clear(); }
};

// Two sources with different stamp spacings merge into one node; a slow relay on one branch in
// one run changes every thread's timing but must not change the order.
std::string MergeGraph(double relay_sleep_ms) {
  return "mode: lockstep\nnodes:\n"
         "  - {type: test_source, name: a, params: {count: 40, stamp_step_ns: 1000}, remap: {out: "
         "ta}}\n"
         "  - {type: test_source, name: b, params: {count: 30, stamp_step_ns: 1500}, remap: {out: "
         "tb0}}\n"
         "  - {type: test_relay, name: slow, params: {sleep_ms: " +
         std::to_string(relay_sleep_ms) +
         "}, remap: {in: tb0, out: tb}}\n"
         "  - {type: test_merge, name: merge, remap: {a: ta, b: tb}, queues: {a: {capacity: 2}, b: "
         "{capacity: 1}}}\n"
         "  - {type: test_sink, name: sink, remap: {in: out}}\n";
}

std::vector<std::pair<int64_t, std::string>> MergeOrderOf(const std::string& node) {
  std::vector<std::pair<int64_t, std::string>> v;
  for (const auto& e : TestLog::Get().Entries(node)) v.emplace_back(e.stamp_ns, e.port);
  return v;
}

std::vector<std::pair<int64_t, std::string>> MergeOrder() {
  return MergeOrderOf("merge");
}

TEST_F(ExecutorTest, LockstepGivesIdenticalOutputTwiceWhateverTheTiming) {
  RunResult r1 = RunYaml(MergeGraph(0.0));
  ASSERT_TRUE(r1.ok) << r1.error;
  auto first = MergeOrder();
  TestLog::Get().Clear();
  RunResult r2 = RunYaml(MergeGraph(1.0));
  ASSERT_TRUE(r2.ok) << r2.error;
  auto second = MergeOrder();
  ASSERT_EQ(first.size(), 70u);
  EXPECT_EQ(first, second);
  // Independent answer: a stable sort of both streams by stamp, 'a' winning ties.
  std::vector<std::pair<int64_t, std::string>> expected;
  for (int i = 0; i < 40; ++i) expected.emplace_back(i * 1000, "a");
  for (int i = 0; i < 30; ++i) expected.emplace_back(i * 1500, "b");
  std::stable_sort(expected.begin(), expected.end(),
                   [](const auto& x, const auto& y) { return x.first < y.first; });
  EXPECT_EQ(first, expected);
  EXPECT_EQ(TestLog::Get().Entries("sink").size(), 70u);
}

// An optional input that no node publishes is closed from the start: the node takes its other
// input to the end; published, it merges as any input does. A required one is a launch error.
TEST_F(ExecutorTest, AnOptionalInputWithoutPublisherIsClosedFromTheStart) {
  const std::string source =
      "mode: lockstep\nnodes:\n"
      "  - {type: test_source, name: a, params: {count: 5, stamp_step_ns: 10}, remap: {out: ta}}\n";
  RunResult alone =
      RunYaml(source + "  - {type: test_optional_merge, name: m, remap: {a: ta, b: nowhere}}\n");
  ASSERT_TRUE(alone.ok) << alone.error;
  EXPECT_EQ(MergeOrderOf("m").size(), 5u);
  EXPECT_TRUE(TestLog::Get().Flag("m", "eos"));
  TestLog::Get().Clear();
  RunResult both = RunYaml(source +
                           "  - {type: test_source, name: b, params: {count: 3, stamp_step_ns: "
                           "10}, remap: {out: tb}}\n"
                           "  - {type: test_optional_merge, name: m, remap: {a: ta, b: tb}}\n");
  ASSERT_TRUE(both.ok) << both.error;
  const std::vector<std::pair<int64_t, std::string>> expected = {
      {0, "a"}, {0, "b"}, {10, "a"}, {10, "b"}, {20, "a"}, {20, "b"}, {30, "a"}, {40, "a"}};
  EXPECT_EQ(MergeOrderOf("m"), expected);
  try {
    BuildGraph(LoadLaunchString(
        source + "  - {type: test_merge, name: m, remap: {a: ta, b: nowhere}}\n", "g.yaml"));
    ADD_FAILURE() << "a required input without publisher was accepted";
  } catch (const LaunchError& e) {
    EXPECT_NE(std::string(e.what()).find("which no node publishes"), std::string::npos);
  }
}

// A serial graph runs one node's code at a time, yet merges exactly as the overlapping graph
// does; the same graph without `serial` overlaps (so the check could fail). Blocking queues of
// capacity 1 and 2 make publishers wait on consumers, which must not deadlock the turn.
TEST_F(ExecutorTest, SerialGraphRunsOneNodeAtATimeWithTheSameResult) {
  const std::string graph = MergeGraph(1.0);
  RunResult overlapping = RunYaml(graph);
  ASSERT_TRUE(overlapping.ok) << overlapping.error;
  const auto expected = MergeOrder();
  EXPECT_GE(TestLog::Get().MaxActive(), 2) << "without serial, the nodes should overlap";
  TestLog::Get().Clear();
  RunResult serial = RunYaml("serial: true\n" + graph);
  ASSERT_TRUE(serial.ok) << serial.error;
  EXPECT_EQ(MergeOrder(), expected);
  EXPECT_EQ(TestLog::Get().MaxActive(), 1);
  EXPECT_EQ(TestLog::Get().Entries("sink").size(), 70u);
}

// Letting a message go is the releasing node's work: the last holder's release can free a large
// payload (a learner's field, a frame's samples), which in a serial graph must not overlap the
// next node's hook, or the timings of both are wrong. Two sinks share each message, so the
// release falls to whichever lets it go last; without `serial` the frees overlap the hooks.
TEST_F(ExecutorTest, SerialGraphReleasesMessagesInsideTheTurn) {
  const std::string graph =
      "mode: lockstep\nnodes:\n"
      "  - {type: test_source, name: src, params: {count: 30, free_ms: 2}}\n"
      "  - {type: test_sink, name: a, params: {sleep_ms: 1}, remap: {in: out}}\n"
      "  - {type: test_sink, name: b, params: {sleep_ms: 1}, remap: {in: out}}\n";
  RunResult overlapping = RunYaml(graph);
  ASSERT_TRUE(overlapping.ok) << overlapping.error;
  EXPECT_GE(TestLog::Get().MaxActive(), 2) << "without serial, the frees should overlap";
  TestLog::Get().Clear();
  RunResult serial = RunYaml("serial: true\n" + graph);
  ASSERT_TRUE(serial.ok) << serial.error;
  EXPECT_EQ(TestLog::Get().MaxActive(), 1) << "a message was let go outside the turn";
  EXPECT_EQ(TestLog::Get().Entries("a").size(), 30u);
  EXPECT_EQ(TestLog::Get().Entries("b").size(), 30u);
}

// Each node's thread carries its name (cut to the kernel's 15 characters), so that top -H, perf
// and gdb say which node a busy thread is.
TEST_F(ExecutorTest, NodeThreadsAreNamedAfterTheirNodes) {
  std::atomic<bool> done{false};
  std::set<std::string> seen;
  std::thread run([&] {
    RunResult r = RunYaml(
        "nodes:\n  - {type: test_source, name: src, params: {count: 20}}\n"
        "  - {type: test_relay, name: a_relay_with_a_long_name, params: {sleep_ms: 10}, remap: "
        "{in: out, out: relayed}}\n"
        "  - {type: test_sink, name: sink, remap: {in: relayed}}\n");
    EXPECT_TRUE(r.ok) << r.error;
    done = true;
  });
  while (!done && !seen.count("a_relay_with_a_")) {
    std::error_code ec;  // a listing that fails sees nothing this round
    for (const auto& task : std::filesystem::directory_iterator("/proc/self/task", ec)) {
      std::ifstream comm(task.path() / "comm");
      std::string name;
      if (std::getline(comm, name)) seen.insert(name);
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  run.join();
  EXPECT_TRUE(seen.count("a_relay_with_a_")) << "no thread named after the relay";
}

TEST_F(ExecutorTest, SerialNeedsLockstep) {
  try {
    LoadLaunchString("mode: realtime\nserial: true\nnodes: []\n", "g.yaml");
    FAIL() << "serial realtime graph accepted";
  } catch (const LaunchError& e) {
    EXPECT_NE(std::string(e.what()).find("g.yaml:2"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("lockstep"), std::string::npos) << e.what();
  }
}

TEST_F(ExecutorTest, EndOfStreamDrainsEveryMessageAndExits) {
  RunResult r = RunYaml(
      "nodes:\n  - {type: test_source, name: src, params: {count: 25}}\n"
      "  - {type: test_relay, name: relay, remap: {in: out, out: relayed}}\n"
      "  - {type: test_sink, name: sink, remap: {in: relayed}}\n");
  ASSERT_TRUE(r.ok) << r.error;
  EXPECT_EQ(TestLog::Get().Entries("sink").size(), 25u);
  EXPECT_TRUE(TestLog::Get().Flag("src", "eos"));
  EXPECT_TRUE(TestLog::Get().Flag("relay", "eos"));
  EXPECT_TRUE(TestLog::Get().Flag("sink", "eos"));
  ASSERT_EQ(r.stats.size(), 3u);
  EXPECT_EQ(r.stats[1].inputs[0].messages, 25u);
  EXPECT_EQ(r.stats[1].outputs[0].messages, 25u);
  EXPECT_EQ(r.stats[1].calls, 25u);
}

// A node that declares it only forwards its input is left out: its reader reads the source's
// topic and gets every message, by pointer and in order, and the node never runs. It stays
// where its output's topic has another publisher, and where its input's has none.
TEST_F(ExecutorTest, APlainForwarderIsLeftOutWhereThatChangesNothingItsReadersGet) {
  const std::string chain =
      "nodes:\n  - {type: test_source, name: src, params: {count: 12}}\n"
      "  - {type: test_relay, name: fwd, params: {forwarding: true}, remap: {in: out, out: f1}}\n"
      "  - {type: test_relay, name: fwd2, params: {forwarding: true}, remap: {in: f1, out: f2}}\n"
      "  - {type: test_sink, name: sink, remap: {in: f2}}\n";
  const auto g = BuildGraph(LoadLaunchString(chain, "g.yaml"));
  ASSERT_EQ(g->slots.size(), 2u);
  ASSERT_EQ(g->left_out.size(), 2u);
  EXPECT_EQ(g->left_out[0].node, "node 'fwd' (test_relay)");
  EXPECT_EQ(g->left_out[0].from_topic, "out");
  EXPECT_EQ(g->left_out[0].to_topic, "f1");
  EXPECT_EQ(g->slots[1]->node->inputs()[0]->topic(), "out");
  RunResult r = RunGraph(g);
  ASSERT_TRUE(r.ok) << r.error;
  const auto sent = TestLog::Get().Entries("src"), got = TestLog::Get().Entries("sink");
  ASSERT_EQ(got.size(), 12u);
  ASSERT_EQ(sent.size(), 12u);
  for (size_t k = 0; k < got.size(); ++k) {
    EXPECT_EQ(got[k].payload, sent[k].payload) << k;
    EXPECT_EQ(got[k].stamp_ns, sent[k].stamp_ns) << k;
  }
  EXPECT_TRUE(TestLog::Get().Entries("fwd").empty());
  // Another publisher on its output's topic: the topic merges two streams, so it stays.
  TestLog::Get().Clear();
  const auto merged = BuildGraph(LoadLaunchString(
      "nodes:\n  - {type: test_source, name: src, params: {count: 3}}\n"
      "  - {type: test_source, name: other, params: {count: 3}, remap: {out: f1}}\n"
      "  - {type: test_relay, name: fwd, params: {forwarding: true}, remap: {in: out, out: f1}}\n"
      "  - {type: test_sink, name: sink, remap: {in: f1}}\n",
      "g.yaml"));
  EXPECT_EQ(merged->slots.size(), 4u);
  EXPECT_TRUE(merged->left_out.empty());
  // Not declared: it runs.
  r = RunYaml(
      "nodes:\n  - {type: test_source, name: src, params: {count: 3}}\n"
      "  - {type: test_relay, name: relay, remap: {in: out, out: f1}}\n"
      "  - {type: test_sink, name: sink, remap: {in: f1}}\n");
  ASSERT_TRUE(r.ok) << r.error;
  EXPECT_EQ(TestLog::Get().Entries("relay").size(), 3u);
  // Its input unpublished: the error names it, not its reader.
  try {
    BuildGraph(
        LoadLaunchString("nodes:\n  - {type: test_relay, name: fwd, params: {forwarding: true}, "
                         "remap: {in: nowhere}}\n"
                         "  - {type: test_sink, name: sink}\n",
                         "g.yaml"));
    FAIL() << "built a graph whose forwarder reads an unpublished topic";
  } catch (const LaunchError& e) {
    EXPECT_NE(std::string(e.what()).find("node 'fwd' (test_relay) input 'in'"), std::string::npos)
        << e.what();
  }
}

TEST_F(ExecutorTest, PayloadsTravelTheGraphByPointer) {
  RunResult r = RunYaml(
      "nodes:\n  - {type: test_source, name: src, params: {count: 5}}\n"
      "  - {type: test_relay, name: r1, remap: {in: out, out: o1}}\n"
      "  - {type: test_relay, name: r2, remap: {in: o1, out: o2}}\n"
      "  - {type: test_sink, name: sink, remap: {in: o2}}\n"
      "  - {type: test_sink, name: tap, remap: {in: out}}\n");
  ASSERT_TRUE(r.ok) << r.error;
  auto sent = TestLog::Get().Entries("src");
  auto got = TestLog::Get().Entries("sink");
  auto tapped = TestLog::Get().Entries("tap");
  ASSERT_EQ(sent.size(), 5u);
  ASSERT_EQ(got.size(), 5u);
  ASSERT_EQ(tapped.size(), 5u);
  for (size_t i = 0; i < sent.size(); ++i) {
    EXPECT_EQ(sent[i].payload, got[i].payload) << "message " << i << " was copied";
    EXPECT_EQ(sent[i].pixels, got[i].pixels) << "pixels of message " << i << " were copied";
    EXPECT_EQ(sent[i].payload, tapped[i].payload) << "fan-out copied message " << i;
  }
}

TEST_F(ExecutorTest, ThrowingNodeStopsTheGraphWithinASecondAndIsNamed) {
  auto t0 = std::chrono::steady_clock::now();
  // An endless source, and a relay that throws on its fifth message.
  RunResult r = RunYaml(
      "mode: lockstep\nnodes:\n"
      "  - {type: test_source, name: src, params: {endless: true, period_ms: 1}}\n"
      "  - {type: test_relay, name: faulty, params: {throw_at: 4}, remap: {in: out, out: o1}}\n"
      "  - {type: test_sink, name: sink, remap: {in: o1}}\n");
  double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_FALSE(r.ok);
  EXPECT_EQ(r.failed_node, "faulty");
  EXPECT_NE(r.error.find("injected failure in relay"), std::string::npos) << r.error;
  EXPECT_TRUE(r.stuck_nodes.empty());
  EXPECT_LT(s, 1.0) << "shutdown took " << s << " s";
}

TEST_F(ExecutorTest, ThrowingSourceFailsTheRun) {
  RunResult r = RunYaml(
      "nodes:\n  - {type: test_source, name: src, params: {count: 10, throw_at: 3}}\n"
      "  - {type: test_sink, name: sink, remap: {in: out}}\n");
  EXPECT_FALSE(r.ok);
  EXPECT_EQ(r.failed_node, "src");
  EXPECT_EQ(TestLog::Get().Entries("src").size(), 3u);
}

// A failure drains what the other nodes accepted: the sink gets every message the source sent
// before it threw, though it is slower than the source (with an immediate abort it got 1 or 2).
TEST_F(ExecutorTest, AFailingSourceLetsTheNodesDownstreamFinishWhatTheyAccepted) {
  RunResult r = RunYaml(
      "mode: realtime\nnodes:\n  - {type: test_source, name: src, params: {count: 100, throw_at: "
      "6}}\n"
      "  - {type: test_sink, name: sink, params: {sleep_ms: 20}, remap: {in: out},"
      " queues: {in: {policy: blocking, capacity: 8}}}\n");
  EXPECT_FALSE(r.ok);
  EXPECT_EQ(r.failed_node, "src");
  EXPECT_EQ(TestLog::Get().Entries("sink").size(), 6u);
}

TEST_F(ExecutorTest, NodeThatIgnoresStopIsReportedNotWaitedFor) {
  auto t0 = std::chrono::steady_clock::now();
  RunOptions options;
  options.failure_drain_s = 0.3;
  RunResult r = RunYaml(
      "nodes:\n  - {type: test_source, name: src, params: {count: 100, throw_at: 1, period_ms: "
      "50}}\n"
      "  - {type: test_stubborn, name: stubborn, remap: {out: quiet}}\n",
      options);
  double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_FALSE(r.ok);
  ASSERT_EQ(r.stuck_nodes.size(), 1u);
  EXPECT_EQ(r.stuck_nodes[0], "stubborn");
  EXPECT_LT(s, 2.0);
}

TEST_F(ExecutorTest, RealtimeKeepLastDropsForASlowConsumerAndCountsThem) {
  RunResult r = RunYaml(
      "mode: realtime\nnodes:\n  - {type: test_source, name: src, params: {count: 60}}\n"
      "  - {type: test_sink, name: sink, params: {sleep_ms: 2}, remap: {in: out},"
      " queues: {in: {policy: keep_last, capacity: 1}}}\n");
  ASSERT_TRUE(r.ok) << r.error;
  const PortStats& in = r.stats[1].inputs[0];
  EXPECT_GT(in.dropped, 0u);
  EXPECT_EQ(in.messages + in.dropped, 60u);
  EXPECT_EQ(TestLog::Get().Entries("sink").size(), in.messages);
  EXPECT_EQ(in.policy, "keep_last(1)");
}

TEST_F(ExecutorTest, LockstepNeverDropsEvenWithKeepLastRequested) {
  RunResult r = RunYaml(
      "mode: lockstep\nnodes:\n  - {type: test_source, name: src, params: {count: 60}}\n"
      "  - {type: test_sink, name: sink, params: {sleep_ms: 0.5}, remap: {in: out},"
      " queues: {in: {policy: keep_last, capacity: 1}}}\n");
  ASSERT_TRUE(r.ok) << r.error;
  EXPECT_EQ(r.stats[1].inputs[0].dropped, 0u);
  EXPECT_EQ(TestLog::Get().Entries("sink").size(), 60u);
  EXPECT_EQ(r.stats[1].inputs[0].policy, "blocking(1)");
}

TEST_F(ExecutorTest, DeadlockIsDetectedAndDescribed) {
  // Two relays feeding each other, with nothing to start them: both wait forever.
  RunOptions options;
  options.deadlock_timeout_s = 0.3;
  RunResult r = RunYaml(
      "nodes:\n  - {type: test_relay, name: x, remap: {in: ty, out: tx}}\n"
      "  - {type: test_relay, name: y, remap: {in: tx, out: ty}}\n",
      options);
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.error.find("deadlock"), std::string::npos) << r.error;
  EXPECT_NE(r.error.find("node 'x' (test_relay) waits for input on ty"), std::string::npos)
      << r.error;
}

TEST_F(ExecutorTest, InterruptStopsSourcesAndDrainsCleanly) {
  std::atomic<int> interrupts{0};
  RunOptions options;
  options.interrupts = &interrupts;
  auto graph = BuildGraph(LoadLaunchString(
      "nodes:\n  - {type: test_source, name: src, params: {endless: true, period_ms: 2}}\n"
      "  - {type: test_sink, name: sink, remap: {in: out}}\n",
      "g.yaml"));
  std::thread ctrl_c([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    interrupts = 1;
  });
  RunResult r = RunGraph(graph, options);
  ctrl_c.join();
  EXPECT_TRUE(r.ok) << r.error;
  EXPECT_TRUE(r.interrupted);
  EXPECT_TRUE(TestLog::Get().Flag("sink", "eos"));
  EXPECT_EQ(TestLog::Get().Entries("sink").size(), TestLog::Get().Entries("src").size());
  EXPECT_GT(TestLog::Get().Entries("sink").size(), 5u);
}

TEST_F(ExecutorTest, StatisticsAsJson) {
  RunResult r = RunYaml(
      "nodes:\n  - {type: test_source, name: src, params: {count: 7}}\n"
      "  - {type: test_sink, name: sink, remap: {in: out}}\n");
  nlohmann::json j = StatsToJson(r);
  EXPECT_TRUE(j["ok"].get<bool>());
  ASSERT_EQ(j["nodes"].size(), 2u);
  EXPECT_EQ(j["nodes"][1]["name"], "sink");
  EXPECT_EQ(j["nodes"][1]["inputs"][0]["messages"], 7);
  EXPECT_EQ(j["nodes"][0]["outputs"][0]["messages"], 7);
  EXPECT_GE(j["nodes"][1]["processing_ms"]["p90"].get<double>(),
            j["nodes"][1]["processing_ms"]["p50"].get<double>());
  EXPECT_NE(FormatStats(r).find("sink"), std::string::npos);
}

}  // namespace
}  // namespace relume::graph
