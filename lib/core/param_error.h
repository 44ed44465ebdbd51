#pragma once
// ParamError: a library parameter struct holds a value it cannot work with. name() is the
// parameter's own name, which is also the key a node reads it under, so that a launch-file error
// can point at the very key that is wrong.

#include <stdexcept>
#include <string>

namespace relume::core {

class ParamError : public std::invalid_argument {
 public:
  ParamError(std::string name, const std::string& what)
      : std::invalid_argument(name + " " + what), name_(std::move(name)), what_(what) {}
  const std::string& name() const { return name_; }
  // The complaint without the name: "must be in (0, 1)".
  const std::string& complaint() const { return what_; }

 private:
  std::string name_, what_;
};

}  // namespace relume::core
