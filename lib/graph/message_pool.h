#pragma once
// MessagePool<T>: messages a producer writes over once every consumer has let go of them, so that
// their large buffers (a frame's surface samples: 12.6 MB at 640x480) keep their pages from frame
// to frame. Allocated anew each frame, glibc hands such a buffer back to the kernel or to another
// thread's arena often enough that a fifth of room_a's frames faulted all of it in again
// (3,075 faults, 13-20 ms against 5 ms of ray-casting).
//
// A pooled message is free when the pool holds its only reference: consumers receive it as a
// shared_ptr<const T> and nothing else can take a new one. One producer thread calls Acquire.

#include <atomic>
#include <cstddef>
#include <memory>
#include <vector>

namespace relume::graph {

template <class T>
class MessagePool {
 public:
  // At most `capacity` messages are kept; beyond them, Acquire makes unpooled ones.
  explicit MessagePool(size_t capacity) : capacity_(capacity) { slots_.reserve(capacity); }

  // A pooled message no consumer holds (as its last writer left it: write every field), or a new
  // one, default-constructed, while the pool has room or every kept one is still held.
  // unshared(m) may add what else a consumer could keep (the pixels of an image message, which a
  // consumer's cv::Mat shares without holding the message); it is asked only of a message no
  // consumer holds.
  std::shared_ptr<T> Acquire() {
    return Acquire([](const T&) { return true; });
  }
  template <class Unshared>
  std::shared_ptr<T> Acquire(Unshared unshared) {
    for (std::shared_ptr<T>& s : slots_) {
      if (s.use_count() == 1 && unshared(*s)) {
        // The consumers' releases (acq_rel decrements) happen before our writes.
        std::atomic_thread_fence(std::memory_order_acquire);
        ++reused_;
        return s;
      }
    }
    ++made_;
    auto m = std::make_shared<T>();
    if (slots_.size() < capacity_) slots_.push_back(m);
    return m;
  }

  size_t kept() const { return slots_.size(); }
  size_t reused() const { return reused_; }
  size_t made() const { return made_; }

 private:
  size_t capacity_;
  std::vector<std::shared_ptr<T>> slots_;
  size_t reused_ = 0, made_ = 0;
};

}  // namespace relume::graph
