#pragma once
// What every harness shares: the input as a file (the loaders take paths, as users give them),
// and the one rule an input may not break. A loader may accept the input or throw; if it throws,
// the message must name the file it was given. Anything else (a crash, a sanitizer report, a
// hang past libFuzzer's -timeout, an allocation past -malloc_limit_mb, or an error that names
// no file) is a finding.

#include <sys/stat.h>
#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <fstream>
#include <string>
#include <utility>
#include <vector>

namespace relume::fuzz {

// The folder's path for the exit handler, which runs after the function-local statics are
// gone: a pointer, deliberately never freed.
inline std::string*& ScratchForExit() {
  static std::string* path = nullptr;
  return path;
}

// A folder of this process's own, so that parallel fuzzers do not share inputs.
inline const std::string& Scratch() {
  static const std::string dir = [] {
    const char* tmp = std::getenv("TMPDIR");
    std::string d = std::string(tmp && *tmp ? tmp : "/tmp") + "/relume_fuzz_" +
                    std::to_string(static_cast<long>(getpid()));
    mkdir(d.c_str(), 0700);
    // Gone when the process ends normally (a crash leaves it, beside the crash's input).
    ScratchForExit() = new std::string(d);
    std::atexit([] {
      std::error_code ec;
      std::filesystem::remove_all(*ScratchForExit(), ec);
    });
    return d;
  }();
  return dir;
}

inline std::string WriteFile(const std::string& name, const uint8_t* data, size_t size) {
  const std::string path = Scratch() + "/" + name;
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  if (!out) {
    std::fprintf(stderr, "fuzz: cannot write %s\n", path.c_str());
    std::abort();
  }
  return path;
}

inline std::string WriteFile(const std::string& name, const std::string& text) {
  return WriteFile(name, reinterpret_cast<const uint8_t*>(text.data()), text.size());
}

// Runs load(); an exception is accepted only if its message names one of `paths` (the file
// given, or one it includes).
template <class F>
void ExpectLoadOrNamedError(const std::vector<std::string>& paths, F&& load) {
  try {
    load();
  } catch (const std::exception& e) {
    const std::string what = e.what();
    for (const auto& p : paths)
      if (what.find(p) != std::string::npos) return;
    std::fprintf(stderr, "fuzz: error does not name %s: %s\n", paths.front().c_str(), what.c_str());
    std::abort();
  }
}

template <class F>
void ExpectLoadOrNamedError(const std::string& path, F&& load) {
  ExpectLoadOrNamedError(std::vector<std::string>{path}, std::forward<F>(load));
}

}  // namespace relume::fuzz
