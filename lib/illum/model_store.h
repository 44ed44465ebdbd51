#pragma once
// ModelStore: the learned models in copy-on-write chunks. A snapshot shares the chunks as they
// are; the learner clones a chunk only when it next writes to one that a snapshot still holds, so
// publishing a snapshot every frame copies just the chunks that frame touched, never the whole set.

#include <memory>
#include <vector>

#include "lib/illum/local_model.h"

namespace relume::illum {

using ModelChunk = std::vector<LocalModel>;

class ModelStore {
 public:
  static constexpr size_t kChunk = 2048;

  size_t size() const { return size_; }
  const LocalModel& operator[](size_t i) const { return (*chunks_[i / kChunk])[i % kChunk]; }
  uint32_t Add(const LocalModel& m);
  // Makes the chunk holding model i private to this store (clones it if a snapshot shares it).
  // Call before writing, on one thread; then Write() may run concurrently for distinct models.
  void Own(size_t i);
  LocalModel& Write(size_t i) { return (*chunks_[i / kChunk])[i % kChunk]; }
  // Makes room for `more` models, and the partly filled last chunk private: until then, Add()
  // neither moves the chunk table nor replaces a chunk, so another thread may meanwhile Own()
  // and Write() existing models of other chunks (and of the last, which Own() leaves alone).
  void Reserve(size_t more);
  std::vector<std::shared_ptr<const ModelChunk>> Share() const;
  size_t chunk_copies() const { return chunk_copies_; }

 private:
  std::vector<std::shared_ptr<ModelChunk>> chunks_;
  size_t size_ = 0;
  size_t chunk_copies_ = 0;
};

}  // namespace relume::illum
