#pragma once
// QueuePolicy: what a subscription does when its consumer falls behind.
//
//  - keep_last(N): the publisher never waits. When N messages are queued, the oldest is dropped
//    and counted in MessageQueue::Stats::dropped. For live sensors, where fresh beats complete.
//  - blocking(N):  the publisher waits while N messages are queued (back-pressure). Nothing is
//    dropped, so replay is deterministic. Lockstep runs use it for every subscription.
//
// A capacity of 0 is rejected: a queue that holds nothing would drop or block every message.

#include <cstddef>
#include <stdexcept>
#include <string>

namespace relume::graph {

struct QueuePolicy {
  enum class Kind { kKeepLast, kBlocking };
  Kind kind = Kind::kKeepLast;
  size_t capacity = 4;

  static QueuePolicy KeepLast(size_t n) { return Make(Kind::kKeepLast, n); }
  static QueuePolicy Blocking(size_t n) { return Make(Kind::kBlocking, n); }

  std::string ToString() const {
    return std::string(kind == Kind::kKeepLast ? "keep_last(" : "blocking(") +
           std::to_string(capacity) + ")";
  }

 private:
  static QueuePolicy Make(Kind kind, size_t n) {
    if (n == 0) throw std::invalid_argument("queue capacity must be at least 1");
    QueuePolicy p;
    p.kind = kind;
    p.capacity = n;
    return p;
  }
};

}  // namespace relume::graph
