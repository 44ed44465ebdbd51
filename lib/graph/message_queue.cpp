#include "lib/graph/message_queue.h"

#include "lib/graph/serial_turn.h"

namespace relume::graph {

MessageQueue::MessageQueue(std::string topic, std::type_index type, QueuePolicy policy,
                           WakeSignal* consumer, std::atomic<uint64_t>* progress)
    : topic_(std::move(topic)),
      type_(type),
      policy_(policy),
      consumer_(consumer),
      progress_(progress) {}

bool MessageQueue::Push(Envelope e, std::atomic<bool>* waiting) {
  {
    std::unique_lock<std::mutex> lock(mutex_);
    if (closed_ || aborted_) return false;
    if (items_.size() >= policy_.capacity) {
      if (policy_.kind == QueuePolicy::Kind::kKeepLast) {
        items_.pop_front();
        ++stats_.dropped;
      } else {
        if (waiting) waiting->store(true);
        SerialTurn* turn = HeldTurn();
        while (items_.size() >= policy_.capacity && !closed_ && !aborted_) {
          // The turn is given up and taken back with the queue unlocked: the consumer takes the
          // queue's lock while it holds the turn.
          if (turn) {
            lock.unlock();
            turn->Give();
            lock.lock();
          }
          not_full_.wait(lock,
                         [&] { return items_.size() < policy_.capacity || closed_ || aborted_; });
          if (turn) {
            lock.unlock();
            turn->Take();
            lock.lock();
          }
        }
        if (waiting) waiting->store(false);
        if (closed_ || aborted_) return false;
      }
    }
    items_.push_back(std::move(e));
    ++stats_.pushed;
    if (items_.size() > stats_.high_water) stats_.high_water = items_.size();
  }
  Touch();
  if (consumer_) consumer_->Notify();
  return true;
}

std::optional<Envelope> MessageQueue::TryPop() {
  std::optional<Envelope> out;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (items_.empty()) return std::nullopt;
    out = std::move(items_.front());
    items_.pop_front();
    ++stats_.popped;
  }
  not_full_.notify_all();
  Touch();
  return out;
}

MessageQueue::Peek MessageQueue::Look() const {
  std::lock_guard<std::mutex> lock(mutex_);
  Peek p;
  if (!items_.empty()) p.head_stamp_ns = items_.front().stamp_ns;
  p.closed = closed_ || aborted_;
  return p;
}

std::optional<int64_t> MessageQueue::HeadStamp() const {
  std::lock_guard<std::mutex> lock(mutex_);
  if (items_.empty()) return std::nullopt;
  return items_.front().stamp_ns;
}

bool MessageQueue::Empty() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return items_.empty();
}

bool MessageQueue::Finished() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return (closed_ || aborted_) && items_.empty();
}

bool MessageQueue::Closed() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return closed_ || aborted_;
}

void MessageQueue::Close() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    closed_ = true;
  }
  not_full_.notify_all();
  Touch();
  if (consumer_) consumer_->Notify();
}

void MessageQueue::Abort() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    aborted_ = true;
    stats_.dropped += items_.size();
    items_.clear();
  }
  not_full_.notify_all();
  if (consumer_) consumer_->Notify();
}

MessageQueue::Stats MessageQueue::stats() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return stats_;
}

}  // namespace relume::graph
