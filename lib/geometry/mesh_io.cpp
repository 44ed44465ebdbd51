#include "lib/geometry/mesh_io.h"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>

#include <assimp/postprocess.h>
#include <assimp/scene.h>
#include <Eigen/Geometry>
#include <assimp/Importer.hpp>

#include "lib/geometry/ply_header.h"

namespace relume::geometry {

size_t DropDegenerateTriangles(core::TriangleMesh* mesh, double area_epsilon_m2) {
  const auto& v = mesh->vertices;
  size_t kept = 0;
  const int n = static_cast<int>(v.size());
  for (const auto& t : mesh->triangles) {
    bool ok = t.minCoeff() >= 0 && t.maxCoeff() < n && t[0] != t[1] && t[1] != t[2] && t[0] != t[2];
    if (ok) {
      const Eigen::Vector3d a = v[t[0]].cast<double>(), b = v[t[1]].cast<double>(),
                            c = v[t[2]].cast<double>();
      const double area2 = (b - a).cross(c - a).norm();
      ok = std::isfinite(area2) && 0.5 * area2 > area_epsilon_m2;
    }
    if (ok) mesh->triangles[kept++] = t;
  }
  const size_t dropped = mesh->triangles.size() - kept;
  mesh->triangles.resize(kept);
  return dropped;
}

namespace {

void Append(const aiScene* scene, const aiNode* node, const aiMatrix4x4& parent,
            core::TriangleMesh* out) {
  const aiMatrix4x4 world = parent * node->mTransformation;
  for (unsigned m = 0; m < node->mNumMeshes; ++m) {
    if (node->mMeshes[m] >= scene->mNumMeshes) continue;
    const aiMesh* mesh = scene->mMeshes[node->mMeshes[m]];
    const int base = static_cast<int>(out->vertices.size());
    const bool colors = mesh->HasVertexColors(0);
    for (unsigned i = 0; i < mesh->mNumVertices; ++i) {
      const aiVector3D p = world * mesh->mVertices[i];
      out->vertices.emplace_back(p.x, p.y, p.z);
      if (colors) {
        const aiColor4D& c = mesh->mColors[0][i];
        out->vertex_colors.emplace_back(c.r, c.g, c.b);
      }
    }
    for (unsigned f = 0; f < mesh->mNumFaces; ++f) {
      const aiFace& face = mesh->mFaces[f];
      // Points and lines carry no surface. A polygon of more than kMaxPolygonCorners corners is
      // no face of a room mesh, but a corrupt list count (a malformed PLY made Assimp return
      // one of 21 million corners, found by fuzz/run.sh): dropped.
      constexpr unsigned kMaxPolygonCorners = 256;
      if (face.mNumIndices < 3 || face.mNumIndices > kMaxPolygonCorners || !face.mIndices) continue;
      // An index past this mesh's vertices must not land on another mesh's: -1 is dropped as
      // degenerate.
      auto index = [&](unsigned k) {
        return face.mIndices[k] < mesh->mNumVertices ? base + static_cast<int>(face.mIndices[k])
                                                     : -1;
      };
      // Polygons as fans, here rather than by Assimp's aiProcess_Triangulate, which aborts on
      // some malformed faces (an ai_assert, found by fuzz/run.sh). Room meshes are triangles
      // and convex quads, for which a fan is exact.
      for (unsigned k = 1; k + 1 < face.mNumIndices; ++k)
        out->triangles.emplace_back(index(0), index(k), index(k + 1));
    }
  }
  for (unsigned c = 0; c < node->mNumChildren; ++c) Append(scene, node->mChildren[c], world, out);
}

}  // namespace

std::shared_ptr<EmbreeScene> MakeMeshScene(const core::TriangleMesh& mesh) {
  auto scene = std::make_shared<EmbreeScene>(std::make_shared<const EmbreeDevice>());
  scene->AddMesh(mesh);
  scene->Commit();
  return scene;
}

std::shared_ptr<EmbreeScene> LoadMeshScene(const std::string& path) {
  return MakeMeshScene(LoadMesh(path));
}

void SaveMeshPly(const core::TriangleMesh& mesh, const std::string& path) {
  std::ofstream out(path);
  if (!out) throw MeshError(path + ": cannot write mesh");
  out << "ply\nformat ascii 1.0\nelement vertex " << mesh.vertices.size()
      << "\nproperty float x\nproperty float y\nproperty float z\nelement face "
      << mesh.triangles.size() << "\nproperty list uchar int vertex_indices\nend_header\n";
  char buf[128];
  for (const auto& v : mesh.vertices) {
    std::snprintf(buf, sizeof buf, "%.9g %.9g %.9g\n", v.x(), v.y(), v.z());
    out << buf;
  }
  for (const auto& t : mesh.triangles) out << "3 " << t[0] << " " << t[1] << " " << t[2] << "\n";
  if (!out) throw MeshError(path + ": cannot write mesh");
}

core::TriangleMesh LoadMesh(const std::string& path, MeshLoadReport* report) {
  if (!std::filesystem::is_regular_file(path)) throw MeshError(path + ": mesh file not found");
  std::string ext = std::filesystem::path(path).extension().string();
  for (auto& c : ext) c = static_cast<char>(std::tolower(c));
  if (ext == ".ply") CheckPlyFile(path);
  Assimp::Importer importer;
  // No post-processing: vertices stay as they are (no joining, no normal generation), so that
  // indices match the file, and Append triangulates.
  const aiScene* scene = importer.ReadFile(path, 0);
  if (!scene || !scene->mRootNode || (scene->mFlags & AI_SCENE_FLAGS_INCOMPLETE)) {
    throw MeshError(path + ": cannot read mesh: " + importer.GetErrorString());
  }
  core::TriangleMesh mesh;
  mesh.source = path;
  Append(scene, scene->mRootNode, aiMatrix4x4(), &mesh);
  if (mesh.vertex_colors.size() != mesh.vertices.size()) mesh.vertex_colors.clear();
  const size_t read = mesh.triangles.size();
  const size_t dropped = DropDegenerateTriangles(&mesh);
  if (report) *report = {read, dropped};
  if (dropped > 0) {
    std::cerr << "relume: " << path << ": dropped " << dropped << " degenerate triangle"
              << (dropped == 1 ? "" : "s") << " of " << read << "\n";
  }
  if (mesh.triangles.empty()) throw MeshError(path + ": mesh has no valid triangle");
  return mesh;
}

}  // namespace relume::geometry
