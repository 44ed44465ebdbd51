#include "lib/illum/model_store.h"

namespace relume::illum {

uint32_t ModelStore::Add(const LocalModel& m) {
  if (size_ % kChunk == 0) {
    chunks_.push_back(std::make_shared<ModelChunk>());
    chunks_.back()->reserve(kChunk);
  } else {
    Own(size_);
  }
  chunks_.back()->push_back(m);
  return static_cast<uint32_t>(size_++);
}

void ModelStore::Reserve(size_t more) {
  chunks_.reserve((size_ + more + kChunk - 1) / kChunk + 1);
  if (size_ % kChunk != 0) Own(size_ - 1);
}

void ModelStore::Own(size_t i) {
  auto& c = chunks_[i / kChunk];
  // use_count only falls while we look (snapshots are released elsewhere, never taken), so a
  // count of 1 is safe to trust.
  if (c.use_count() > 1) {
    auto copy = std::make_shared<ModelChunk>();
    copy->reserve(kChunk);
    copy->assign(c->begin(), c->end());
    c = std::move(copy);
    ++chunk_copies_;
  }
}

std::vector<std::shared_ptr<const ModelChunk>> ModelStore::Share() const {
  return {chunks_.begin(), chunks_.end()};
}

}  // namespace relume::illum
