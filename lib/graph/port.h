#pragma once
// Typed ports. An InputPort<T> owns the callback a message of type T is delivered to; an
// OutputPort<T> fans a std::shared_ptr<const T> out to every subscriber's queue without copying
// the payload. Ports are created only through Node::DeclareInput / DeclareOutput.

#include <atomic>
#include <functional>
#include <memory>
#include <string>
#include <typeindex>
#include <vector>

#include "lib/graph/message_queue.h"
#include "lib/graph/queue_policy.h"

namespace relume::graph {

struct PortInfo {
  std::string name;
  std::type_index type;
  std::string type_name;
  std::string description;
  // An input that a graph may leave without publisher: it is then closed from the start, and
  // the node runs as if its stream had ended before it began.
  bool optional = false;
};

class InputPortBase {
 public:
  InputPortBase(PortInfo info, QueuePolicy default_policy)
      : info_(std::move(info)), default_policy_(default_policy) {}
  virtual ~InputPortBase() = default;
  const PortInfo& info() const { return info_; }
  const QueuePolicy& default_policy() const { return default_policy_; }
  // Marks the input optional (PortInfo::optional); for chaining after DeclareInput.
  InputPortBase& Optional() {
    info_.optional = true;
    return *this;
  }

  // Set when the graph is wired; null for an unconnected port of a node built for listing.
  MessageQueue* queue() const { return queue_.get(); }
  void set_queue(std::shared_ptr<MessageQueue> q) { queue_ = std::move(q); }
  const std::string& topic() const { return topic_; }
  void set_topic(std::string t) { topic_ = std::move(t); }

  virtual void Dispatch(const Envelope& e) = 0;

 private:
  PortInfo info_;
  QueuePolicy default_policy_;
  std::shared_ptr<MessageQueue> queue_;
  std::string topic_;
};

template <class T>
class InputPort final : public InputPortBase {
 public:
  using Callback = std::function<void(const std::shared_ptr<const T>&)>;
  InputPort(PortInfo info, QueuePolicy policy, Callback cb)
      : InputPortBase(std::move(info), policy), cb_(std::move(cb)) {}
  void Dispatch(const Envelope& e) override { cb_(std::static_pointer_cast<const T>(e.payload)); }

 private:
  Callback cb_;
};

// A topic joins the output ports that publish on it to the queues of the inputs that read it.
// It closes those queues when its last publisher has finished.
struct Topic {
  std::string name;
  std::type_index type;
  std::string type_name;
  std::vector<std::shared_ptr<MessageQueue>> subscribers;
  std::atomic<int> open_publishers{0};

  Topic(std::string n, std::type_index t, std::string tn)
      : name(std::move(n)), type(t), type_name(std::move(tn)) {}
};

class OutputPortBase {
 public:
  explicit OutputPortBase(PortInfo info) : info_(std::move(info)) {}
  virtual ~OutputPortBase() = default;
  const PortInfo& info() const { return info_; }

  const std::string& topic_name() const { return topic_name_; }
  void set_topic_name(std::string t) { topic_name_ = std::move(t); }
  void Bind(std::shared_ptr<Topic> topic, std::atomic<bool>* blocked_flag) {
    topic_ = std::move(topic);
    blocked_flag_ = blocked_flag;
  }
  uint64_t published() const { return published_.load(); }
  // The inputs that read this port's topic (fixed once the graph is built): a node may leave out
  // work whose only use is a port no one reads.
  size_t subscribers() const { return topic_ ? topic_->subscribers.size() : 0; }

  // Ends publication on this port; the topic closes its queues after its last publisher.
  void Finish();

 protected:
  bool PublishErased(Envelope e);

 private:
  PortInfo info_;
  std::string topic_name_;
  std::shared_ptr<Topic> topic_;
  std::atomic<bool>* blocked_flag_ = nullptr;
  std::atomic<uint64_t> published_{0};
  bool finished_ = false;
};

template <class T>
class OutputPort final : public OutputPortBase {
 public:
  using OutputPortBase::OutputPortBase;
  // Delivers msg to every subscriber. May wait under blocking subscriptions. Returns false when
  // the graph is stopping and the message reached no-one.
  bool Publish(std::shared_ptr<const T> msg) {
    const int64_t stamp = msg->header.stamp_ns;
    return PublishErased(Envelope{std::move(msg), stamp});
  }
  bool Publish(T&& value) { return Publish(std::make_shared<const T>(std::move(value))); }
};

}  // namespace relume::graph
