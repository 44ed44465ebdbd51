#include "lib/geometry/ply_header.h"

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <vector>

#include "lib/geometry/mesh_io.h"

namespace relume::geometry {
namespace {

int TypeBytes(const std::string& t) {
  static const std::map<std::string, int> kBytes = {
      {"char", 1},  {"uchar", 1},   {"int8", 1},   {"uint8", 1},  {"short", 2}, {"ushort", 2},
      {"int16", 2}, {"uint16", 2},  {"int", 4},    {"uint", 4},   {"int32", 4}, {"uint32", 4},
      {"float", 4}, {"float32", 4}, {"double", 8}, {"float64", 8}};
  const auto it = kBytes.find(t);
  return it == kBytes.end() ? 0 : it->second;
}

bool IsIntegerType(const std::string& t) {
  return TypeBytes(t) > 0 && t.find("float") == std::string::npos && t != "double";
}

bool IsSignedType(const std::string& t) {
  return t[0] != 'u';
}

struct Property {
  bool list = false;
  int bytes = 0;  // a scalar's, or a list's count
  bool count_signed = false;
  int item_bytes = 0;
  uint64_t max_count = 0;
};

struct Element {
  std::string name;
  uint64_t count = 0;
  uint64_t min_bytes = 0;  // per element: its scalars and its lists' counts
  std::vector<Property> properties;
};

uint64_t MaxCount(const std::string& count_type) {
  const int bytes = TypeBytes(count_type);
  const uint64_t all = bytes >= 8 ? ~0ull : (1ull << (8 * bytes)) - 1;
  return IsSignedType(count_type) ? all >> 1 : all;
}

uint64_t ReadBinaryCount(const unsigned char* p, const Property& prop, bool big_endian) {
  uint64_t v = 0;
  for (int i = 0; i < prop.bytes; ++i) {
    const int k = big_endian ? i : prop.bytes - 1 - i;
    v = (v << 8) | p[k];
  }
  if (prop.count_signed && prop.bytes < 8 && (v >> (8 * prop.bytes - 1)) & 1)
    return ~0ull;  // negative
  return v;
}

// Assimp sizes a list from its count before reading its items, so a corrupt count asks for
// gigabytes (fuzz/run.sh). Every count must fit in what is left of the body.
void CheckBinaryBody(const std::string& path, const std::vector<Element>& elements,
                     const std::string& body, bool big_endian) {
  const auto* p = reinterpret_cast<const unsigned char*>(body.data());
  uint64_t at = 0;
  const uint64_t size = body.size();
  for (const auto& e : elements) {
    for (uint64_t item = 0; item < e.count; ++item) {
      for (const auto& prop : e.properties) {
        if (size - at < static_cast<uint64_t>(prop.bytes))
          throw MeshError(path + ": PLY body ends inside element '" + e.name + "' item " +
                          std::to_string(item) + " (truncated?)");
        if (!prop.list) {
          at += prop.bytes;
          continue;
        }
        const uint64_t n = ReadBinaryCount(p + at, prop, big_endian);
        at += prop.bytes;
        if (n > prop.max_count || n > (size - at) / prop.item_bytes)
          throw MeshError(path + ": PLY element '" + e.name + "' item " + std::to_string(item) +
                          ": list count " +
                          (n == ~0ull ? std::string("is negative")
                                      : std::to_string(n) + " runs past the file's end") +
                          " (corrupt?)");
        at += n * prop.item_bytes;
      }
    }
  }
}

bool ParseNumber(const std::string& token, double* value) {
  char* end = nullptr;
  *value = std::strtod(token.c_str(), &end);
  return !token.empty() && end == token.c_str() + token.size();
}

// An ASCII body is one line per item with exactly the values its properties need, so Assimp's
// token-stream reading and a line-by-line reading agree.
void CheckAsciiBody(const std::string& path, int first_body_line,
                    const std::vector<Element>& elements, const std::string& body) {
  std::istringstream lines(body);
  std::string line;
  int number = first_body_line - 1;
  auto next_line = [&](std::vector<std::string>* tokens) {
    while (std::getline(lines, line)) {
      ++number;
      tokens->clear();
      std::istringstream words(line);
      for (std::string w; words >> w;) tokens->push_back(w);
      if (!tokens->empty()) return true;
    }
    return false;
  };
  std::vector<std::string> tokens;
  for (const auto& e : elements) {
    for (uint64_t item = 0; item < e.count; ++item) {
      if (!next_line(&tokens))
        throw MeshError(path + ": PLY body ends before element '" + e.name + "' item " +
                        std::to_string(item) + " (truncated?)");
      const std::string where = path + ":" + std::to_string(number) + ": element '" + e.name + "' ";
      size_t at = 0;
      for (const auto& prop : e.properties) {
        double v = 0;
        if (at >= tokens.size()) throw MeshError(where + "has too few values");
        if (!ParseNumber(tokens[at], &v))
          throw MeshError(where + "value '" + tokens[at].substr(0, 32) + "' is not a number");
        ++at;
        if (!prop.list) continue;
        if (!(v >= 0) || v != std::floor(v) || v > static_cast<double>(prop.max_count) ||
            v > static_cast<double>(tokens.size() - at))
          throw MeshError(where + "list count '" + tokens[at - 1].substr(0, 32) +
                          "' is not a whole number of the values that follow it");
        for (size_t end = at + static_cast<size_t>(v); at < end; ++at) {
          if (!ParseNumber(tokens[at], &v))
            throw MeshError(where + "value '" + tokens[at].substr(0, 32) + "' is not a number");
        }
      }
      if (at != tokens.size())
        throw MeshError(where + "has " + std::to_string(tokens.size()) +
                        " values, its properties " + "take " + std::to_string(at));
    }
  }
}

}  // namespace

PlyHeaderSummary CheckPlyFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw MeshError(path + ": cannot open mesh");
  const uint64_t file_bytes = std::filesystem::file_size(path);
  PlyHeaderSummary out;
  std::vector<Element> elements;
  uint64_t header_bytes = 0;
  bool ended = false, ascii = false, big_endian = false;
  std::string line;
  constexpr uint64_t kMaxHeaderBytes = 1 << 16;
  int number = 1;
  for (; !ended && std::getline(in, line); ++number) {
    header_bytes += line.size() + 1;
    if (header_bytes > kMaxHeaderBytes)
      throw MeshError(path + ": PLY header longer than 64 KiB (no end_header?)");
    if (!line.empty() && line.back() == '\r') line.pop_back();
    const std::string where = path + ":" + std::to_string(number) + ": ";
    // Assimp splits header lines on any whitespace, '\r' included, so a stray control byte
    // can hide a second header inside a line (fuzz/run.sh found one that crashed it).
    for (char ch : line) {
      if (static_cast<unsigned char>(ch) < 0x20 && ch != '\t')
        throw MeshError(where + "control character in the PLY header");
    }
    std::istringstream words(line);
    std::vector<std::string> all;
    for (std::string w; words >> w;) all.push_back(w);
    words.clear();
    words.str(line);
    std::string key;
    words >> key;
    auto expect_words = [&](size_t n) {
      if (all.size() != n) throw MeshError(where + "malformed '" + key + "' line");
    };
    if (number == 1) {
      if (line != "ply") throw MeshError(path + ": not a PLY file (no 'ply' on its first line)");
      continue;
    }
    if (key == "format") {
      expect_words(3);
      if (ascii || out.binary) throw MeshError(where + "a second format line");
      std::string f, v;
      words >> f >> v;
      if (f == "ascii") {
        ascii = true;
      } else if (f == "binary_little_endian" || f == "binary_big_endian") {
        out.binary = true;
        big_endian = f == "binary_big_endian";
      } else {
        throw MeshError(where + "unknown PLY format '" + f + "'");
      }
      if (v != "1.0") throw MeshError(where + "PLY version '" + v + "' (expected 1.0)");
    } else if (key == "comment" || key == "obj_info" || key.empty()) {
    } else if (key == "element") {
      expect_words(3);
      Element e;
      std::string count;
      words >> e.name >> count;
      if (e.name.empty() || count.empty() || count.size() > 12 ||
          count.find_first_not_of("0123456789") != std::string::npos)
        throw MeshError(where + "element needs a name and a count");
      e.count = std::stoull(count);
      for (const auto& other : elements) {
        if (other.name == e.name) throw MeshError(where + "a second element '" + e.name + "'");
      }
      elements.push_back(e);
      if (e.name == "vertex") out.vertices = e.count;
      if (e.name == "face") out.faces = e.count;
    } else if (key == "property") {
      if (elements.empty()) throw MeshError(where + "property before any element");
      std::string type;
      words >> type;
      if (type == "list") {
        expect_words(5);
        std::string count_type, item_type, name;
        words >> count_type >> item_type >> name;
        if (TypeBytes(count_type) == 0 || TypeBytes(item_type) == 0 || name.empty())
          throw MeshError(where + "malformed list property");
        if (!IsIntegerType(count_type))
          throw MeshError(where + "list count type '" + count_type + "' is not an integer type");
        elements.back().min_bytes += TypeBytes(count_type);
        elements.back().properties.push_back({true, TypeBytes(count_type), IsSignedType(count_type),
                                              TypeBytes(item_type), MaxCount(count_type)});
      } else {
        expect_words(3);
        std::string name;
        words >> name;
        if (TypeBytes(type) == 0 || name.empty())
          throw MeshError(where + "unknown property type '" + type + "'");
        elements.back().min_bytes += TypeBytes(type);
        elements.back().properties.push_back({false, TypeBytes(type), false, 0, 0});
      }
    } else if (key == "end_header") {
      expect_words(1);
      ended = true;
    } else {
      throw MeshError(where + "unknown PLY header line '" + key + "'");
    }
  }
  if (!ended) throw MeshError(path + ": PLY header has no end_header");
  if (!ascii && !out.binary) throw MeshError(path + ": PLY header has no format line");
  const uint64_t body = file_bytes - std::min(file_bytes, header_bytes);
  uint64_t need = 0;
  for (const auto& e : elements) {
    // Each element needs a byte (binary) or a line (ASCII, two bytes at least) at the least.
    const uint64_t each = ascii ? 2 : std::max<uint64_t>(1, e.min_bytes);
    if (e.count > body / each + 1)
      throw MeshError(path + ": PLY element '" + e.name + "' declares " + std::to_string(e.count) +
                      " items, more than the file's " + std::to_string(body) +
                      " body bytes can hold (truncated?)");
    need += e.count * each;
  }
  if (out.binary ? need > body : need > body + 1) {
    throw MeshError(path + ": PLY body is " + std::to_string(body) + " bytes, its header needs " +
                    std::to_string(need) + " at least (truncated?)");
  }
  std::string rest(static_cast<size_t>(body), '\0');
  in.read(rest.data(), static_cast<std::streamsize>(rest.size()));
  rest.resize(static_cast<size_t>(in.gcount()));
  if (out.binary) {
    CheckBinaryBody(path, elements, rest, big_endian);
  } else {
    CheckAsciiBody(path, number, elements, rest);
  }
  return out;
}

}  // namespace relume::geometry
