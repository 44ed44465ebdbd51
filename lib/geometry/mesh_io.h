#pragma once
// Mesh files: PLY (ASCII or binary), OBJ and glTF, read through Assimp with every node's transform
// applied. Degenerate triangles (repeated vertices, zero area, non-finite coordinates) are dropped
// and counted; a mesh with no valid triangle is an error.

#include <memory>
#include <stdexcept>
#include <string>

#include "lib/core/triangle_mesh.h"
#include "lib/geometry/embree_scene.h"

namespace relume::geometry {

class MeshError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct MeshLoadReport {
  size_t triangles_read = 0;
  size_t degenerate_dropped = 0;
};

core::TriangleMesh LoadMesh(const std::string& path, MeshLoadReport* report = nullptr);

// A committed Embree scene of the mesh, on a device of its own: what every node and offline tool
// that ray-casts against a room mesh starts from.
std::shared_ptr<EmbreeScene> MakeMeshScene(const core::TriangleMesh& mesh);
std::shared_ptr<EmbreeScene> LoadMeshScene(const std::string& path);

// Writes an ASCII PLY (vertices, triangles). Throws MeshError naming the path on failure.
void SaveMeshPly(const core::TriangleMesh& mesh, const std::string& path);

// Drops degenerate triangles in place; returns how many. area_epsilon_m2 is the smallest area
// kept.
size_t DropDegenerateTriangles(core::TriangleMesh* mesh, double area_epsilon_m2 = 1e-12);

}  // namespace relume::geometry
