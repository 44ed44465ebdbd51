#include "lib/illum/model_store.h"

namespace relume::illum {

namespace {
std::shared_ptr<ModelChunk> NewChunk() {
  auto c = std::make_shared<ModelChunk>();
  // Reserved whole, so that a chunk's keys never move while it fills (KeyTable points at them).
  c->records.reserve(ModelStore::kChunk);
  c->keys.reserve(ModelStore::kChunk);
  return c;
}
}  // namespace

uint32_t ModelStore::Add(const LocalModel& m, const ReachKey& key) {
  if (size_ % kChunk == 0) {
    chunks_.push_back(NewChunk());
    key_chunks_.push_back(chunks_.back()->keys.data());
  } else {
    Own(size_);
  }
  chunks_.back()->records.push_back(m);
  chunks_.back()->keys.push_back(key);
  return static_cast<uint32_t>(size_++);
}

void ModelStore::Reserve(size_t more) {
  const size_t chunks = (size_ + more + kChunk - 1) / kChunk + 1;
  chunks_.reserve(chunks);
  key_chunks_.reserve(chunks);
  if (size_ % kChunk != 0) Own(size_ - 1);
}

void ModelStore::Own(size_t i) {
  const size_t c = i / kChunk;
  auto& chunk = chunks_[c];
  // use_count only falls while we look (snapshots are released elsewhere, never taken), so a
  // count of 1 is safe to trust.
  if (chunk.use_count() > 1) {
    auto copy = NewChunk();
    copy->records.assign(chunk->records.begin(), chunk->records.end());
    copy->keys.assign(chunk->keys.begin(), chunk->keys.end());
    chunk = std::move(copy);
    key_chunks_[c] = chunk->keys.data();
    ++chunk_copies_;
  }
}

void ModelStore::Truncate(size_t n) {
  if (n >= size_) return;
  const size_t chunks = (n + kChunk - 1) / kChunk;
  chunks_.resize(chunks);
  key_chunks_.resize(chunks);
  if (n % kChunk != 0) {
    Own(n - 1);
    chunks_.back()->records.resize(n % kChunk);
    chunks_.back()->keys.resize(n % kChunk);
  }
  size_ = n;
}

std::vector<std::shared_ptr<const ModelChunk>> ModelStore::Share() const {
  return {chunks_.begin(), chunks_.end()};
}

}  // namespace relume::illum
