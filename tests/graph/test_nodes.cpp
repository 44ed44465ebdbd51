#include "tests/graph/test_nodes.h"

#include <algorithm>
#include <stdexcept>
#include <thread>

#include "lib/graph/node_registry.h"
#include "msgs/image_msg.h"
#include "msgs/pose_stamped.h"
#include "msgs/surface_samples.h"

namespace relume::test {

TestLog& TestLog::Get() {
  static TestLog log;
  return log;
}
void TestLog::Add(const std::string& node, LogEntry e) {
  std::lock_guard<std::mutex> lock(mutex_);
  entries_[node].push_back(std::move(e));
}
std::vector<LogEntry> TestLog::Entries(const std::string& node) {
  std::lock_guard<std::mutex> lock(mutex_);
  return entries_[node];
}
bool TestLog::Flag(const std::string& node, const std::string& what) {
  std::lock_guard<std::mutex> lock(mutex_);
  return flags_[node + "/" + what];
}
void TestLog::SetFlag(const std::string& node, const std::string& what) {
  std::lock_guard<std::mutex> lock(mutex_);
  flags_[node + "/" + what] = true;
}
void TestLog::Keep(const std::string& node, std::shared_ptr<const void> message) {
  std::lock_guard<std::mutex> lock(mutex_);
  kept_[node].push_back(std::move(message));
}
std::vector<std::shared_ptr<const void>> TestLog::Kept(const std::string& node) {
  std::lock_guard<std::mutex> lock(mutex_);
  return kept_[node];
}
void TestLog::Enter() {
  std::lock_guard<std::mutex> lock(mutex_);
  max_active_ = std::max(max_active_, ++active_);
}
void TestLog::Exit() {
  std::lock_guard<std::mutex> lock(mutex_);
  --active_;
}
int TestLog::MaxActive() {
  std::lock_guard<std::mutex> lock(mutex_);
  return max_active_;
}
void TestLog::Clear() {
  std::lock_guard<std::mutex> lock(mutex_);
  active_ = max_active_ = 0;
  entries_.clear();
  flags_.clear();
  kept_.clear();
}

namespace {

using msgs::ImageMsg;

class TestSource : public graph::Node {
 public:
  explicit TestSource(const graph::NodeConfig& c)
      : Node(c),
        count_(DeclareParam<int>("count", 10, "", "messages to publish")),
        period_ms_(DeclareParam<double>("period_ms", 0.0, "ms", "stamp spacing and pacing")),
        throw_at_(DeclareParam<int>("throw_at", -1, "", "throw before this message")),
        endless_(DeclareParam<bool>("endless", false, "", "never end by itself")),
        stamp_step_(DeclareParam<int>("stamp_step_ns", 1000, "ns", "stamp spacing")),
        bgr_(DeclareParam<std::vector<double>>("bgr", {}, "", "solid colour image instead")),
        size_(DeclareParam<std::vector<double>>("size", {64, 48}, "px", "size with bgr")),
        free_ms_(DeclareParam<double>("free_ms", 0.0, "ms",
                                      "work done where the last holder lets a message go")),
        out_(DeclareOutput<ImageMsg>("out", "numbered images")) {}

  bool Tick() override {
    if (!endless_ && i_ >= count_) return false;
    if (i_ == throw_at_)
      throw std::runtime_error("injected failure at message " + std::to_string(i_));
    TestLog::Get().Enter();
    if (period_ms_ > 0)
      std::this_thread::sleep_for(std::chrono::duration<double, std::milli>(period_ms_));
    auto msg = std::make_shared<ImageMsg>();
    msg->header.stamp_ns = static_cast<int64_t>(i_) * stamp_step_;
    msg->header.seq = i_;
    msg->name = name();
    if (bgr_.size() == 3) {
      msg->image = cv::Mat(static_cast<int>(size_.at(1)), static_cast<int>(size_.at(0)), CV_8UC3,
                           cv::Scalar(bgr_[0], bgr_[1], bgr_[2]));
    } else {
      msg->image = cv::Mat(2, 3, CV_8UC1, cv::Scalar(i_ % 256));
    }
    TestLog::Get().Add(name(), {msg->header.stamp_ns, msg.get(), msg->image.data, "out"});
    TestLog::Get().Exit();
    if (free_ms_ > 0) {
      // Freeing a large payload is work too, done on whichever thread lets the message go last.
      const double ms = free_ms_;
      out_.Publish(std::shared_ptr<const ImageMsg>(new ImageMsg(*msg), [ms](const ImageMsg* m) {
        TestLog::Get().Enter();
        std::this_thread::sleep_for(std::chrono::duration<double, std::milli>(ms));
        delete m;
        TestLog::Get().Exit();
      }));
    } else {
      out_.Publish(std::shared_ptr<const ImageMsg>(std::move(msg)));
    }
    ++i_;
    return true;
  }
  void OnEndOfStream() override { TestLog::Get().SetFlag(name(), "eos"); }

 private:
  int count_;
  double period_ms_;
  int throw_at_;
  bool endless_;
  int stamp_step_;
  std::vector<double> bgr_, size_;
  double free_ms_;
  graph::OutputPort<ImageMsg>& out_;
  int i_ = 0;
};

class TestRelay : public graph::Node {
 public:
  explicit TestRelay(const graph::NodeConfig& c)
      : Node(c),
        throw_at_(DeclareParam<int>("throw_at", -1, "", "throw on this message index")),
        sleep_ms_(DeclareParam<double>("sleep_ms", 0.0, "ms", "work per message")),
        out_(DeclareOutput<ImageMsg>("out", "the input, same pointer")) {
    DeclareInput<ImageMsg>(
        "in", [this](const std::shared_ptr<const ImageMsg>& m) { On(m); }, "images");
    // It logs what it forwards, so a test can tell whether it ran.
    if (DeclareParam<bool>("forwarding", false, "", "declare itself a plain forwarder")) {
      DeclareForwarding("in", "out");
    }
  }
  void OnEndOfStream() override { TestLog::Get().SetFlag(name(), "eos"); }

 private:
  void On(const std::shared_ptr<const ImageMsg>& m) {
    if (n_++ == throw_at_) throw std::runtime_error("injected failure in relay");
    TestLog::Get().Enter();
    if (sleep_ms_ > 0)
      std::this_thread::sleep_for(std::chrono::duration<double, std::milli>(sleep_ms_));
    TestLog::Get().Add(name(), {m->header.stamp_ns, m.get(), m->image.data, "in"});
    TestLog::Get().Exit();
    out_.Publish(m);
  }
  int throw_at_;
  double sleep_ms_;
  graph::OutputPort<ImageMsg>& out_;
  int n_ = 0;
};

class TestMerge : public graph::Node {
 public:
  explicit TestMerge(const graph::NodeConfig& c)
      : Node(c), out_(DeclareOutput<ImageMsg>("out", "inputs in merge order")) {
    DeclareInput<ImageMsg>(
        "a", [this](const auto& m) { On(m, "a"); }, "first input");
    DeclareInput<ImageMsg>(
        "b", [this](const auto& m) { On(m, "b"); }, "second input");
  }

 private:
  void On(const std::shared_ptr<const ImageMsg>& m, const std::string& port) {
    TestLog::Get().Add(name(), {m->header.stamp_ns, m.get(), m->image.data, port});
    out_.Publish(m);
  }
  graph::OutputPort<ImageMsg>& out_;
};

// As test_merge, with its second input optional.
class TestOptionalMerge : public graph::Node {
 public:
  explicit TestOptionalMerge(const graph::NodeConfig& c) : Node(c) {
    DeclareInput<ImageMsg>(
        "a", [this](const auto& m) { On(m, "a"); }, "first input");
    DeclareInput<ImageMsg>(
        "b", [this](const auto& m) { On(m, "b"); }, "second input, optional")
        .Optional();
  }
  void OnEndOfStream() override { TestLog::Get().SetFlag(name(), "eos"); }

 private:
  void On(const std::shared_ptr<const ImageMsg>& m, const std::string& port) {
    TestLog::Get().Add(name(), {m->header.stamp_ns, m.get(), m->image.data, port});
  }
};

class TestSink : public graph::Node {
 public:
  explicit TestSink(const graph::NodeConfig& c)
      : Node(c), sleep_ms_(DeclareParam<double>("sleep_ms", 0.0, "ms", "work per message")) {
    DeclareInput<ImageMsg>(
        "in",
        [this](const std::shared_ptr<const ImageMsg>& m) {
          TestLog::Get().Enter();
          if (sleep_ms_ > 0) {
            std::this_thread::sleep_for(std::chrono::duration<double, std::milli>(sleep_ms_));
          }
          TestLog::Get().Add(name(), {m->header.stamp_ns, m.get(), m->image.data, "in"});
          TestLog::Get().Exit();
        },
        "images");
  }
  void OnEndOfStream() override { TestLog::Get().SetFlag(name(), "eos"); }

 private:
  double sleep_ms_;
};

class TestPoseSink : public graph::Node {
 public:
  explicit TestPoseSink(const graph::NodeConfig& c) : Node(c) {
    DeclareInput<msgs::PoseStamped>(
        "in", [](const auto&) {}, "poses");
  }
};

class TestSamplesSink : public graph::Node {
 public:
  explicit TestSamplesSink(const graph::NodeConfig& c) : Node(c) {
    DeclareInput<msgs::SurfaceSamples>(
        "in", [this](const auto& m) { TestLog::Get().Keep(name(), m); }, "samples, kept");
  }
};

class TestStubborn : public graph::Node {
 public:
  explicit TestStubborn(const graph::NodeConfig& c)
      : Node(c), out_(DeclareOutput<ImageMsg>("out", "nothing, ever")) {}
  bool Tick() override {
    std::this_thread::sleep_for(std::chrono::seconds(3));
    return false;
  }

 private:
  graph::OutputPort<ImageMsg>& out_;
};

}  // namespace
}  // namespace relume::test

RELUME_REGISTER_NODE(relume::test::TestSource, "test_source", "test: numbered ImageMsg source")
RELUME_REGISTER_NODE(relume::test::TestRelay, "test_relay", "test: forwards ImageMsg")
RELUME_REGISTER_NODE(relume::test::TestMerge, "test_merge", "test: records merge order")
RELUME_REGISTER_NODE(relume::test::TestSink, "test_sink", "test: records ImageMsg")
RELUME_REGISTER_NODE(relume::test::TestOptionalMerge, "test_optional_merge",
                     "test: records merge order; its second input optional")
RELUME_REGISTER_NODE(relume::test::TestPoseSink, "test_pose_sink", "test: takes PoseStamped")
RELUME_REGISTER_NODE(relume::test::TestSamplesSink, "test_samples_sink",
                     "test: keeps SurfaceSamples")
RELUME_REGISTER_NODE(relume::test::TestStubborn, "test_stubborn", "test: ignores stop requests")
