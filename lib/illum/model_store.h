#pragma once
// ModelStore: the learned models in copy-on-write chunks, each model's record with its reach key
// (reach_key.h). A snapshot shares the chunks as they are; the learner clones a chunk only when it
// next writes to one that a snapshot still holds, so publishing a snapshot every frame copies just
// the chunks that frame touched, never the whole set. The keys travel with the records, so a
// snapshot's queries test candidates against them without building any.

#include <memory>
#include <vector>

#include "lib/illum/local_model.h"
#include "lib/illum/reach_key.h"

namespace relume::illum {

struct ModelChunk {
  std::vector<LocalModel> records;
  std::vector<ReachKey> keys;  // keys[i]: records[i]'s, in the store's frame (ModelStore)
};

class ModelStore {
 public:
  static constexpr size_t kChunk = KeyTable::kChunk;

  size_t size() const { return size_; }
  const LocalModel& operator[](size_t i) const { return chunks_[i / kChunk]->records[i % kChunk]; }
  // The key of model i, and all keys by id. The table stays valid while models are added after
  // Reserve() and while chunks are made private (Own), which update it in place.
  const ReachKey& key(size_t i) const { return key_chunks_[i / kChunk][i % kChunk]; }
  KeyTable keys() const { return {key_chunks_.data()}; }
  uint32_t Add(const LocalModel& m, const ReachKey& key);
  // Makes the chunk holding model i private to this store (clones it if a snapshot shares it).
  // Call before writing, on one thread; then Write() and WriteKey() may run concurrently for
  // distinct models.
  void Own(size_t i);
  LocalModel& Write(size_t i) { return chunks_[i / kChunk]->records[i % kChunk]; }
  ReachKey& WriteKey(size_t i) { return chunks_[i / kChunk]->keys[i % kChunk]; }
  // Makes room for `more` models, and the partly filled last chunk private: until then, Add()
  // neither moves the chunk tables nor replaces a chunk, so another thread may meanwhile Own()
  // and Write() existing models of other chunks (and of the last, which Own() leaves alone).
  void Reserve(size_t more);
  // Keeps the first n models (n <= size()), dropping the chunks past them; the last kept chunk
  // is made private first.
  void Truncate(size_t n);
  std::vector<std::shared_ptr<const ModelChunk>> Share() const;
  size_t chunk_copies() const { return chunk_copies_; }
  // As the records are counted: the keys held, not the last chunk's room for more.
  size_t KeyBytes() const { return size_ * sizeof(ReachKey); }

 private:
  std::vector<std::shared_ptr<ModelChunk>> chunks_;
  std::vector<const ReachKey*> key_chunks_;  // chunks_[c]->keys.data()
  size_t size_ = 0;
  size_t chunk_copies_ = 0;
};

}  // namespace relume::illum
