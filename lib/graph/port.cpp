#include "lib/graph/port.h"

namespace relume::graph {

bool OutputPortBase::PublishErased(Envelope e) {
  if (!topic_ || finished_) return false;
  published_.fetch_add(1, std::memory_order_relaxed);
  bool delivered = topic_->subscribers.empty();
  for (const auto& q : topic_->subscribers) delivered |= q->Push(e, blocked_flag_);
  return delivered;
}

void OutputPortBase::Finish() {
  if (finished_ || !topic_) return;
  finished_ = true;
  if (topic_->open_publishers.fetch_sub(1) == 1) {
    for (const auto& q : topic_->subscribers) q->Close();
  }
}

}  // namespace relume::graph
