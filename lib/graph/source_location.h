#pragma once
// SourceLocation: where in a user's file a setting came from, so that every error can name it.

#include <string>

namespace relume::graph {

struct SourceLocation {
  std::string file;
  int line = 0;  // 1-based; 0 = unknown
  int column = 0;

  std::string ToString() const {
    std::string s = file.empty() ? std::string("<unknown>") : file;
    if (line > 0) s += ":" + std::to_string(line);
    if (column > 0) s += ":" + std::to_string(column);
    return s;
  }
};

}  // namespace relume::graph
