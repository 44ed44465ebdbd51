#pragma once
// SerialTurn: in a serial graph (LaunchDescription::serial) nodes take turns, and a node runs its
// code only while it holds the graph's one turn. A node that must wait to publish into a full
// blocking queue gives the turn up while it waits (MessageQueue::Push does this through
// HeldTurn), or the consumer it waits for could never run and the graph would deadlock.
// Waiting for input never holds the turn: the executor takes it only around a node's hooks.

#include <mutex>

namespace relume::graph {

class SerialTurn {
 public:
  void Take() { mutex_.lock(); }
  void Give() { mutex_.unlock(); }

 private:
  std::mutex mutex_;
};

// The turn the calling thread holds now, or null (always null outside serial graphs).
inline SerialTurn*& HeldTurn() {
  thread_local SerialTurn* held = nullptr;
  return held;
}

// Holds the turn for a scope, and marks the thread as holding it.
class ScopedTurn {
 public:
  explicit ScopedTurn(SerialTurn* turn) : turn_(turn) {
    if (!turn_) return;
    turn_->Take();
    HeldTurn() = turn_;
  }
  ~ScopedTurn() {
    if (!turn_) return;
    HeldTurn() = nullptr;
    turn_->Give();
  }
  ScopedTurn(const ScopedTurn&) = delete;
  ScopedTurn& operator=(const ScopedTurn&) = delete;

 private:
  SerialTurn* turn_;
};

}  // namespace relume::graph
