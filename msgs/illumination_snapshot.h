#pragma once
// IlluminationSnapshot: a read-only, versioned view of the learned radiance. The field behind the
// pointer is immutable; the learner publishes a new snapshot instead of mutating an old one, so a
// renderer may hold it for as long as it likes while learning goes on (at the price of the
// learner copying what it then changes).
// A learner publishes one message per frame it takes in (the lockstep contract); when it was asked
// for fields only every so many frames, the others carry none (field null): the last field
// published stands. A consumer that needs only the final field (an offline renderer) should hold
// no other: a held field makes the learner copy what it changes.

#include <cstdint>
#include <memory>

#include "lib/core/emitter.h"
#include "lib/core/radiance_field.h"
#include "msgs/header.h"

namespace relume::msgs {

struct IlluminationSnapshot {
  static constexpr const char* kTypeName = "IlluminationSnapshot";
  Header header;  // stamp of the last frame learned from
  uint64_t version = 0;
  std::shared_ptr<const core::RadianceField> field;
  // The emitters fitted to this field or an earlier one (emitter_fitter); null where none was
  // fitted. An empty set means: fitted, and none found.
  std::shared_ptr<const core::EmitterSet> emitters;
  // The learner's last field: its input has ended and it learns no more. Published once, after
  // the last frame, whether or not the same field went out with it.
  bool last = false;
};

}  // namespace relume::msgs
