#include "lib/graph/param.h"

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <sstream>

#include "lib/graph/graph_error.h"

namespace relume::graph {

const char* ToString(ParamType type) {
  switch (type) {
    case ParamType::kBool:
      return "bool";
    case ParamType::kInt:
      return "int";
    case ParamType::kDouble:
      return "double";
    case ParamType::kString:
      return "string";
    case ParamType::kDoubleList:
      return "list of double";
  }
  return "?";
}

namespace {

[[noreturn]] void Fail(const ParamSetting& s, const std::string& context, const std::string& key,
                       const std::string& expected) {
  std::string got;
  if (s.value.IsScalar()) {
    got = "'" + s.value.Scalar() + "'";
  } else if (s.value.IsSequence()) {
    got = "a list";
  } else if (s.value.IsMap()) {
    got = "a map";
  } else {
    got = "nothing";
  }
  throw LaunchError(s.where,
                    context + ": parameter '" + key + "': expected " + expected + ", got " + got);
}

bool ParseDouble(const std::string& text, double* out) {
  if (text.empty()) return false;
  const char* begin = text.c_str();
  char* end = nullptr;
  errno = 0;
  double v = std::strtod(begin, &end);
  if (end == begin || *end != '\0' || errno == ERANGE) return false;
  if (!std::isfinite(v)) return false;  // NaN or Inf never make sense as a parameter
  *out = v;
  return true;
}

bool ParseInt(const std::string& text, int64_t* out) {
  if (text.empty()) return false;
  const char* begin = text.c_str();
  char* end = nullptr;
  errno = 0;
  long long v = std::strtoll(begin, &end, 10);
  if (end == begin || *end != '\0' || errno == ERANGE) return false;
  *out = v;
  return true;
}

}  // namespace

template <>
bool ParseParam<bool>(const ParamSetting& s, const std::string& context, const std::string& key) {
  if (!s.value.IsScalar()) Fail(s, context, key, "true or false");
  const std::string& t = s.value.Scalar();
  if (t == "true" || t == "True" || t == "yes" || t == "on" || t == "1") return true;
  if (t == "false" || t == "False" || t == "no" || t == "off" || t == "0") return false;
  Fail(s, context, key, "true or false");
}

template <>
int64_t ParseParam<int64_t>(const ParamSetting& s, const std::string& context,
                            const std::string& key) {
  int64_t v = 0;
  if (!s.value.IsScalar() || !ParseInt(s.value.Scalar(), &v)) Fail(s, context, key, "an integer");
  return v;
}

template <>
int ParseParam<int>(const ParamSetting& s, const std::string& context, const std::string& key) {
  int64_t v = ParseParam<int64_t>(s, context, key);
  if (v < std::numeric_limits<int>::min() || v > std::numeric_limits<int>::max()) {
    Fail(s, context, key, "an integer within 32 bits");
  }
  return static_cast<int>(v);
}

template <>
double ParseParam<double>(const ParamSetting& s, const std::string& context,
                          const std::string& key) {
  double v = 0;
  if (!s.value.IsScalar() || !ParseDouble(s.value.Scalar(), &v)) {
    Fail(s, context, key, "a finite number");
  }
  return v;
}

template <>
std::string ParseParam<std::string>(const ParamSetting& s, const std::string& context,
                                    const std::string& key) {
  if (!s.value.IsScalar()) Fail(s, context, key, "a string");
  return s.value.Scalar();
}

template <>
std::vector<double> ParseParam<std::vector<double>>(const ParamSetting& s,
                                                    const std::string& context,
                                                    const std::string& key) {
  // A substituted $(arg ...) arrives as text such as "[1, 2, 3]". (yaml-cpp's Node assignment
  // writes through to the shared node, so the parsed list gets its own variable.)
  YAML::Node parsed;
  if (s.value.IsScalar()) {
    try {
      parsed = YAML::Load(s.value.Scalar());
    } catch (const YAML::Exception&) {
      Fail(s, context, key, "a list of numbers");
    }
  }
  const YAML::Node& list = s.value.IsScalar() ? parsed : s.value;
  if (!list.IsSequence()) Fail(s, context, key, "a list of numbers");
  std::vector<double> out;
  for (const auto& item : list) {
    double v = 0;
    if (!item.IsScalar() || !ParseDouble(item.Scalar(), &v)) {
      Fail(s, context, key, "a list of finite numbers");
    }
    out.push_back(v);
  }
  return out;
}

std::string FormatParam(bool v) {
  return v ? "true" : "false";
}
std::string FormatParam(int64_t v) {
  return std::to_string(v);
}
std::string FormatParam(int v) {
  return std::to_string(v);
}
std::string FormatParam(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}
std::string FormatParam(const std::string& v) {
  return "\"" + v + "\"";
}
std::string FormatParam(const std::vector<double>& v) {
  std::ostringstream s;
  s << "[";
  for (size_t i = 0; i < v.size(); ++i) s << (i ? ", " : "") << v[i];
  s << "]";
  return s.str();
}

}  // namespace relume::graph
