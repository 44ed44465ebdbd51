#pragma once
// What the CLI's commands share for their key=value words: the error for bad input (the command
// exits 2 with it), and reading a whole word as a number.

#include <stdexcept>
#include <string>

namespace relume::cli {

struct InputError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// The whole of `value` as a number; an InputError naming `key` otherwise.
inline double ParseNumber(const std::string& key, const std::string& value) {
  try {
    size_t used = 0;
    const double v = std::stod(value, &used);
    if (used == value.size()) return v;
  } catch (const std::exception&) {
  }
  throw InputError("'" + key + "' must be a number, got '" + value + "'");
}

}  // namespace relume::cli
