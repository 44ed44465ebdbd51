#pragma once
// Mesh files: PLY (ASCII or binary), OBJ and glTF, read through Assimp with every node's transform
// applied. Degenerate triangles (repeated vertices, zero area, non-finite coordinates) are dropped
// and counted; a mesh with no valid triangle is an error.

#include <stdexcept>
#include <string>

#include "lib/geometry/triangle_mesh.h"

namespace relume::geometry {

class MeshError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct MeshLoadReport {
  size_t triangles_read = 0;
  size_t degenerate_dropped = 0;
};

TriangleMesh LoadMesh(const std::string& path, MeshLoadReport* report = nullptr);

// Writes an ASCII PLY (vertices, triangles). Throws MeshError naming the path on failure.
void SaveMeshPly(const TriangleMesh& mesh, const std::string& path);

// Drops degenerate triangles in place; returns how many. area_epsilon_m2 is the smallest area
// kept.
size_t DropDegenerateTriangles(TriangleMesh* mesh, double area_epsilon_m2 = 1e-12);

}  // namespace relume::geometry
