#pragma once
// Errors of the graph runtime. LaunchError is a user's configuration mistake and always names the
// file, line and key; GraphError is a failure while building or running a graph.

#include <stdexcept>
#include <string>

#include "lib/graph/source_location.h"

namespace relume::graph {

class LaunchError : public std::runtime_error {
 public:
  LaunchError(const SourceLocation& where, const std::string& what)
      : std::runtime_error(where.ToString() + ": " + what), where_(where) {}
  const SourceLocation& where() const { return where_; }

 private:
  SourceLocation where_;
};

class GraphError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

}  // namespace relume::graph
