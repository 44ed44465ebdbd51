#pragma once
// A PLY file's header, checked before Assimp reads the file. Debian 12's Assimp (5.2) reads
// outside its buffer on some malformed PLY headers (a header without end_header crashed it under
// fuzz/run.sh), and sizes its arrays from the header's counts, so a file is handed to it only
// when its header is well formed and its body can hold what the header declares:
//   ply | format ascii|binary_little_endian|binary_big_endian 1.0 | comment, obj_info |
//   element NAME COUNT | property TYPE NAME | property list COUNT_TYPE TYPE NAME | end_header
// A binary body must hold at least the bytes its elements need (lists counted empty); an ASCII
// body at least one line per element.

#include <cstdint>
#include <string>

namespace relume::geometry {

struct PlyHeaderSummary {
  bool binary = false;
  uint64_t vertices = 0;
  uint64_t faces = 0;
};

// Throws MeshError naming the path and the header line.
PlyHeaderSummary CheckPlyFile(const std::string& path);

}  // namespace relume::geometry
