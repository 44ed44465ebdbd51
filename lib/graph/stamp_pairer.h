#pragma once
// StampPairer<A, B>: pairs two message streams by exactly equal stamps, as ROS message_filters'
// ExactTime policy does. Unpaired messages wait in a bounded buffer; when it is full the oldest
// is dropped and counted. In lockstep runs the executor delivers both streams in stamp order, so
// each pair completes as soon as its second half arrives.

#include <cstdint>
#include <deque>
#include <memory>
#include <optional>
#include <utility>

namespace relume::graph {

template <class A, class B>
class StampPairer {
 public:
  using PtrA = std::shared_ptr<const A>;
  using PtrB = std::shared_ptr<const B>;
  using Pair = std::pair<PtrA, PtrB>;

  explicit StampPairer(size_t capacity = 16) : capacity_(capacity) {}

  std::optional<Pair> AddA(PtrA a) { return Add(std::move(a), as_, bs_, true); }
  std::optional<Pair> AddB(PtrB b) { return Add(std::move(b), bs_, as_, false); }
  uint64_t dropped() const { return dropped_; }

 private:
  template <class X, class Mine, class Theirs>
  std::optional<Pair> Add(X x, Mine& mine, Theirs& theirs, bool is_a) {
    const int64_t stamp = x->header.stamp_ns;
    // Anything on the other side older than this stamp can never be paired any more.
    while (!theirs.empty() && theirs.front()->header.stamp_ns < stamp) {
      theirs.pop_front();
      ++dropped_;
    }
    if (!theirs.empty() && theirs.front()->header.stamp_ns == stamp) {
      auto other = theirs.front();
      theirs.pop_front();
      if constexpr (std::is_same_v<X, PtrA>) {
        return Pair{std::move(x), std::move(other)};
      } else {
        return Pair{std::move(other), std::move(x)};
      }
    }
    (void)is_a;
    mine.push_back(std::move(x));
    if (mine.size() > capacity_) {
      mine.pop_front();
      ++dropped_;
    }
    return std::nullopt;
  }

  size_t capacity_;
  std::deque<PtrA> as_;
  std::deque<PtrB> bs_;
  uint64_t dropped_ = 0;
};

}  // namespace relume::graph
