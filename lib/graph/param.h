#pragma once
// Typed node parameters. A node declares each parameter once, in its constructor, with a default,
// a unit and a description (Node::DeclareParam). The launch file's value arrives as a
// ParamSetting, a YAML node plus where it was written, and is converted here; a value of the
// wrong type is a LaunchError naming the file, line, node and key.

#include <cstdint>
#include <string>
#include <vector>

#include <yaml-cpp/yaml.h>

#include "lib/graph/source_location.h"

namespace relume::graph {

enum class ParamType { kBool, kInt, kDouble, kString, kDoubleList };
const char* ToString(ParamType type);

struct ParamSpec {
  std::string name;
  ParamType type;
  std::string default_text;  // empty with required = true
  bool required = false;
  std::string unit;  // "m", "s", "px", "" for unitless
  std::string description;
};

struct ParamSetting {
  YAML::Node value;  // after $(arg ...) substitution
  SourceLocation where;
};

// Conversion of a setting to T. `context` prefixes errors, e.g. "node 'replay' (dataset_replay)".
template <class T>
T ParseParam(const ParamSetting& setting, const std::string& context, const std::string& key);

template <class T>
constexpr ParamType ParamTypeOf();
template <>
constexpr ParamType ParamTypeOf<bool>() {
  return ParamType::kBool;
}
template <>
constexpr ParamType ParamTypeOf<int64_t>() {
  return ParamType::kInt;
}
template <>
constexpr ParamType ParamTypeOf<int>() {
  return ParamType::kInt;
}
template <>
constexpr ParamType ParamTypeOf<double>() {
  return ParamType::kDouble;
}
template <>
constexpr ParamType ParamTypeOf<std::string>() {
  return ParamType::kString;
}
template <>
constexpr ParamType ParamTypeOf<std::vector<double>>() {
  return ParamType::kDoubleList;
}

std::string FormatParam(bool v);
std::string FormatParam(int64_t v);
std::string FormatParam(int v);
std::string FormatParam(double v);
std::string FormatParam(const std::string& v);
std::string FormatParam(const std::vector<double>& v);

}  // namespace relume::graph
