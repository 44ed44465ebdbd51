// Five-node chain: source -> relay -> relay -> relay -> sink, passing 640x480 RgbdFrames.
//
//   graph_chain_bench [frames=3000] [repeats=5]
//
// Throughput: the source publishes as fast as the blocking(4) queues allow (lockstep), for
// `frames` frames. Baseline: the same four hand-offs as plain function calls on one thread.
// Latency: ping-pong, one frame in flight at a time; the source waits until the sink has seen
// the frame, so no queueing delay is included. Per-hop = end-to-end / 4. Baseline: a single
// hand-off between two threads through a mutex and condition variable, the least any hop can
// cost. Each figure is the median of `repeats` runs. Payloads share one preallocated image, so
// the figures are the runtime's own cost, not the cost of making pixels.
#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <cstdlib>
#include <mutex>
#include <thread>
#include <vector>

#include "lib/core/stats.h"
#include "lib/graph/executor.h"
#include "lib/graph/graph.h"
#include "lib/graph/launch_file.h"
#include "lib/graph/node_registry.h"
#include "lib/graph/process_setup.h"
#include "msgs/rgbd_frame.h"

namespace {

using Clock = std::chrono::steady_clock;
using relume::msgs::RgbdFrame;

int64_t NowNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now().time_since_epoch())
      .count();
}

struct Shared {
  cv::Mat color{480, 640, CV_8UC3, cv::Scalar(1, 2, 3)};
  cv::Mat depth{480, 640, CV_16UC1, cv::Scalar(5000)};
  std::atomic<int64_t> received{0};
  std::vector<double> latency_us;  // written by the sink only
  bool ping_pong = false;
  int64_t frames = 0;
};
Shared g;

class BenchSource : public relume::graph::Node {
 public:
  explicit BenchSource(const relume::graph::NodeConfig& c)
      : Node(c), out_(DeclareOutput<RgbdFrame>("out", "frames")) {}
  bool Tick() override {
    if (i_ >= g.frames) return false;
    if (g.ping_pong) {
      while (g.received.load(std::memory_order_acquire) < i_) std::this_thread::yield();
    }
    auto f = std::make_shared<RgbdFrame>();
    f->header.seq = i_;
    f->header.stamp_ns = NowNs();  // bench only: stamps carry the send time
    f->color_bgr8 = g.color;
    f->depth_raw = g.depth;
    out_.Publish(std::shared_ptr<const RgbdFrame>(std::move(f)));
    ++i_;
    return true;
  }

 private:
  relume::graph::OutputPort<RgbdFrame>& out_;
  int64_t i_ = 0;
};

class BenchRelay : public relume::graph::Node {
 public:
  explicit BenchRelay(const relume::graph::NodeConfig& c)
      : Node(c), out_(DeclareOutput<RgbdFrame>("out", "frames")) {
    DeclareInput<RgbdFrame>(
        "in", [this](const auto& m) { out_.Publish(m); }, "frames");
  }

 private:
  relume::graph::OutputPort<RgbdFrame>& out_;
};

class BenchSink : public relume::graph::Node {
 public:
  explicit BenchSink(const relume::graph::NodeConfig& c) : Node(c) {
    DeclareInput<RgbdFrame>(
        "in",
        [](const std::shared_ptr<const RgbdFrame>& m) {
          g.latency_us.push_back((NowNs() - m->header.stamp_ns) / 1e3);
          g.received.fetch_add(1, std::memory_order_release);
        },
        "frames");
  }
};

const char* kChain =
    "mode: lockstep\nnodes:\n"
    "  - {type: bench_source, name: n0, remap: {out: t0}}\n"
    "  - {type: bench_relay, name: n1, remap: {in: t0, out: t1}}\n"
    "  - {type: bench_relay, name: n2, remap: {in: t1, out: t2}}\n"
    "  - {type: bench_relay, name: n3, remap: {in: t2, out: t3}}\n"
    "  - {type: bench_sink, name: n4, remap: {in: t3}}\n";

struct ChainRun {
  double msgs_per_s;
  std::vector<double> latency_us;
};

ChainRun RunChain(int64_t frames, bool ping_pong) {
  g.received = 0;
  g.latency_us.clear();
  g.latency_us.reserve(frames);
  g.frames = frames;
  g.ping_pong = ping_pong;
  auto graph = relume::graph::BuildGraph(relume::graph::LoadLaunchString(kChain, "chain.yaml"));
  auto t0 = Clock::now();
  auto r = relume::graph::RunGraph(graph);
  double s = std::chrono::duration<double>(Clock::now() - t0).count();
  if (!r.ok) {
    std::fprintf(stderr, "chain failed: %s\n", r.error.c_str());
    std::exit(1);
  }
  return {frames / s, g.latency_us};
}

// Baseline for throughput: four hand-offs as function calls.
double DirectCalls(int64_t frames) {
  std::vector<std::function<void(const std::shared_ptr<const RgbdFrame>&)>> stage(4);
  int64_t seen = 0;
  stage[3] = [&](const auto& m) { seen += m->header.seq >= 0; };
  for (int i = 2; i >= 0; --i) stage[i] = [&, i](const auto& m) { stage[i + 1](m); };
  auto t0 = Clock::now();
  for (int64_t i = 0; i < frames; ++i) {
    auto f = std::make_shared<RgbdFrame>();
    f->header.seq = i;
    f->color_bgr8 = g.color;
    f->depth_raw = g.depth;
    stage[0](std::shared_ptr<const RgbdFrame>(std::move(f)));
  }
  double s = std::chrono::duration<double>(Clock::now() - t0).count();
  if (seen != frames) std::exit(1);
  return frames / s;
}

// Baseline for latency: one mutex + condition-variable hand-off between two threads, ping-pong.
double HandoffLatencyUs(int64_t rounds) {
  std::mutex m;
  std::condition_variable cv;
  int64_t sent = -1, seen = -1;
  int64_t sent_ns = 0;
  std::vector<double> lat;
  lat.reserve(rounds);
  std::thread consumer([&] {
    for (int64_t i = 0; i < rounds; ++i) {
      std::unique_lock<std::mutex> lock(m);
      cv.wait(lock, [&] { return sent == i; });
      lat.push_back((NowNs() - sent_ns) / 1e3);
      seen = i;
      cv.notify_all();
    }
  });
  for (int64_t i = 0; i < rounds; ++i) {
    std::unique_lock<std::mutex> lock(m);
    sent_ns = NowNs();
    sent = i;
    cv.notify_all();
    cv.wait(lock, [&] { return seen == i; });
  }
  consumer.join();
  return relume::core::Median(lat);
}

}  // namespace

RELUME_REGISTER_NODE(BenchSource, "bench_source", "bench: frames as fast as allowed")
RELUME_REGISTER_NODE(BenchRelay, "bench_relay", "bench: forwards frames")
RELUME_REGISTER_NODE(BenchSink, "bench_sink", "bench: records latency")

int main(int argc, char** argv) {
  relume::graph::ConfigureProcessForStreaming();
  const int64_t frames = argc > 1 ? std::atoll(argv[1]) : 3000;
  const int repeats = argc > 2 ? std::atoi(argv[2]) : 5;
  std::vector<double> chain_tp, direct_tp, hop_p50, hop_p99, handoff;
  for (int r = 0; r < repeats; ++r) {
    chain_tp.push_back(RunChain(frames, false).msgs_per_s);
    direct_tp.push_back(DirectCalls(frames));
    ChainRun pp = RunChain(std::min<int64_t>(frames, 2000), true);
    hop_p50.push_back(relume::core::Percentile(pp.latency_us, 0.5) / 4);
    hop_p99.push_back(relume::core::Percentile(pp.latency_us, 0.99) / 4);
    handoff.push_back(HandoffLatencyUs(2000));
  }
  std::printf("five-node chain, 640x480 RgbdFrame, %lld frames, median of %d runs, %u hw threads\n",
              static_cast<long long>(frames), repeats, std::thread::hardware_concurrency());
  std::printf("  throughput        %10.0f msg/s   (direct calls %10.0f msg/s, ratio %.3f)\n",
              relume::core::Median(chain_tp), relume::core::Median(direct_tp),
              relume::core::Median(chain_tp) / relume::core::Median(direct_tp));
  std::printf(
      "  per-hop latency   p50 %7.1f us  p99 %7.1f us   (bare cv hand-off %.1f us, p50 ratio "
      "%.2f)\n",
      relume::core::Median(hop_p50), relume::core::Median(hop_p99), relume::core::Median(handoff),
      relume::core::Median(hop_p50) / relume::core::Median(handoff));
  return 0;
}
