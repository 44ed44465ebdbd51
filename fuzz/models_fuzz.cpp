// Learned model files (models.bin), checksum included: most mutations stop at the checksum, so
// the harness also reseals every input, which lets the fuzzer reach the field checks.
#include <cstring>
#include <vector>

#include "fuzz/fuzz_input.h"
#include "lib/illum/model_file.h"

namespace illum = relume::illum;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  std::vector<uint8_t> bytes(data, data + size);
  auto load = [&] {
    illum::IlluminationLearner learner;
    try {
      illum::LoadModelsFromBytes(bytes, "fuzz.bin", &learner);
    } catch (const illum::ModelFileError& e) {
      if (std::string(e.what()).find("fuzz.bin") == std::string::npos) std::abort();
    }
  };
  load();
  if (size >= 8) {
    const uint64_t sum = illum::ModelFileChecksum(bytes.data(), size - 8);
    std::memcpy(bytes.data() + size - 8, &sum, 8);
    load();
  }
  return 0;
}
