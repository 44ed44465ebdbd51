// Launch files, with an include and its args: the input up to a line "---include---" is the top
// file; what follows is inc.yaml beside it, which the top file may include.
#include "fuzz/fuzz_input.h"
#include "lib/graph/launch_file.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  const std::string cut = "\n---include---\n";
  const size_t at = text.find(cut);
  const std::string inc = relume::fuzz::WriteFile(
      "inc.yaml", at == std::string::npos ? "" : text.substr(at + cut.size()));
  const std::string top = relume::fuzz::WriteFile("top.yaml", text.substr(0, at));
  relume::fuzz::ExpectLoadOrNamedError({top, inc}, [&] { relume::graph::LoadLaunchFile(top); });
  relume::fuzz::ExpectLoadOrNamedError({top, inc}, [&] {
    relume::graph::LoadLaunchFile(top, {{"out", "/tmp/x"}});
  });
  return 0;
}
