#pragma once
// The error of every scene file reader in lib/render: its message names the file, the object or
// part, and the field.

#include <stdexcept>

namespace relume::render {

class SceneFileError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

}  // namespace relume::render
