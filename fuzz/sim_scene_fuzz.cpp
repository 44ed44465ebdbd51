// Sim-scene files, with a base: the input up to a line "---base---" is scene.yaml, the rest is
// base.yaml beside it, which the scene may name as its base.
#include "fuzz/fuzz_input.h"
#include "lib/render/sim_scene.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  const std::string cut = "\n---base---\n";
  const size_t at = text.find(cut);
  const std::string base = relume::fuzz::WriteFile(
      "base.yaml", at == std::string::npos ? "" : text.substr(at + cut.size()));
  const std::string path = relume::fuzz::WriteFile("scene.yaml", text.substr(0, at));
  relume::fuzz::ExpectLoadOrNamedError({path, base}, [&] { relume::render::LoadSimScene(path); });
  return 0;
}
