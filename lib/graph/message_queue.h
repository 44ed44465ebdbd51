#pragma once
// MessageQueue: the bounded FIFO behind one subscription (one input port of one node).
//
// Ownership. A message is published once as std::shared_ptr<const T>; every subscriber's queue
// holds a copy of that pointer, never of the payload. Payloads are immutable after publication,
// so any number of consumers may read one concurrently. A payload lives until the last queue and
// the last consumer have let go of it.
//
// Policy. See QueuePolicy: keep_last drops the oldest and counts it; blocking makes Push wait
// (giving up the graph's turn meanwhile in a serial graph: lib/graph/serial_turn.h).
//
// Threads. Any number of publisher threads may Push; exactly one consumer thread Pops. All
// methods are thread safe. Push allocates only when the deque grows; capacity is bounded.
//
// Lifecycle. Close(): no more publishers; the consumer drains what is left, then sees the queue
// as finished. Abort(): the graph is stopping; waiting publishers are released and their messages
// discarded.

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <typeindex>

#include "lib/graph/queue_policy.h"

namespace relume::graph {

// Type-erased message: the payload pointer and its stamp, which lockstep merging orders by.
struct Envelope {
  std::shared_ptr<const void> payload;
  int64_t stamp_ns = 0;
};

// Wakes one consumer thread that waits on several queues at once.
class WakeSignal {
 public:
  void Notify() {
    { std::lock_guard<std::mutex> lock(mutex_); }
    cv_.notify_all();
  }
  std::mutex& mutex() { return mutex_; }
  std::condition_variable& cv() { return cv_; }

 private:
  std::mutex mutex_;
  std::condition_variable cv_;
};

class MessageQueue {
 public:
  struct Stats {
    uint64_t pushed = 0;   // accepted into the queue
    uint64_t popped = 0;   // handed to the consumer
    uint64_t dropped = 0;  // evicted by keep_last, or discarded on Abort
    size_t high_water = 0;
  };

  // consumer may be null (tests that pop directly). progress, if set, counts every push and pop,
  // which the executor's deadlock watchdog reads.
  MessageQueue(std::string topic, std::type_index type, QueuePolicy policy,
               WakeSignal* consumer = nullptr, std::atomic<uint64_t>* progress = nullptr);

  // Enqueues e. Under blocking(N), waits while full; *waiting (if given) is true meanwhile.
  // Returns false if the queue was closed or aborted (the message is not delivered).
  bool Push(Envelope e, std::atomic<bool>* waiting = nullptr);

  // One consistent look at the queue, for the consumer's choice of its next message.
  struct Peek {
    std::optional<int64_t> head_stamp_ns;  // empty when nothing is queued
    bool closed = false;
  };
  Peek Look() const;

  std::optional<Envelope> TryPop();
  std::optional<int64_t> HeadStamp() const;
  bool Empty() const;
  // Closed and nothing left to pop: the consumer will never see another message.
  bool Finished() const;
  bool Closed() const;

  void Close();
  void Abort();

  const std::string& topic() const { return topic_; }
  std::type_index type() const { return type_; }
  const QueuePolicy& policy() const { return policy_; }
  Stats stats() const;

 private:
  void Touch() {
    if (progress_) progress_->fetch_add(1, std::memory_order_relaxed);
  }

  const std::string topic_;
  const std::type_index type_;
  const QueuePolicy policy_;
  WakeSignal* consumer_;
  std::atomic<uint64_t>* progress_;

  mutable std::mutex mutex_;
  std::condition_variable not_full_;
  std::deque<Envelope> items_;
  bool closed_ = false;
  bool aborted_ = false;
  Stats stats_;
};

}  // namespace relume::graph
