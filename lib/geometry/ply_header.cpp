#include "lib/geometry/ply_header.h"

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

}  // namespace

PlyHeaderSummary CheckPlyFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw MeshError(path + ": cannot open mesh");
  const uint64_t file_bytes = std::filesystem::file_size(path);
  PlyHeaderSummary out;
  struct Element {
    std::string name;
    uint64_t count = 0;
    uint64_t min_bytes = 0;  // per element: its scalars and its lists' counts
  };
  std::vector<Element> elements;
  uint64_t header_bytes = 0;
  bool ended = false, ascii = false;
  std::string line;
  constexpr uint64_t kMaxHeaderBytes = 1 << 16;
  for (int number = 1; !ended && std::getline(in, line); ++number) {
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
        elements.back().min_bytes += TypeBytes(count_type);
      } else {
        expect_words(3);
        std::string name;
        words >> name;
        if (TypeBytes(type) == 0 || name.empty())
          throw MeshError(where + "unknown property type '" + type + "'");
        elements.back().min_bytes += TypeBytes(type);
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
  return out;
}

}  // namespace relume::geometry
