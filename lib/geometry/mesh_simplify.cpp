#include "lib/geometry/mesh_simplify.h"

#include <cmath>
#include <memory>

#include <open3d/geometry/TriangleMesh.h>

#include "lib/core/param_error.h"

namespace relume::geometry {

void Validate(const MeshSimplifyParams& p) {
  if (!(p.cluster_m >= 0) || !std::isfinite(p.cluster_m)) {
    throw core::ParamError("simplify_cluster_m", "must be finite and >= 0 (0 = none)");
  }
  if (!(p.max_error_m >= 0) || !std::isfinite(p.max_error_m)) {
    throw core::ParamError("simplify_error_m", "must be finite and >= 0 (0 = no collapse)");
  }
}

core::TriangleMesh SimplifyMesh(const core::TriangleMesh& mesh, const MeshSimplifyParams& p) {
  Validate(p);
  if (mesh.triangles.empty()) return mesh;
  auto m = std::make_shared<open3d::geometry::TriangleMesh>();
  m->vertices_.reserve(mesh.vertices.size());
  for (const auto& v : mesh.vertices) m->vertices_.push_back(v.cast<double>());
  for (const auto& t : mesh.triangles) m->triangles_.push_back(t);
  const bool colours = mesh.vertex_colors.size() == mesh.vertices.size();
  if (colours) {
    for (const auto& c : mesh.vertex_colors) m->vertex_colors_.push_back(c.cast<double>());
  }
  if (p.cluster_m > 0) {
    m = m->SimplifyVertexClustering(p.cluster_m,
                                    open3d::geometry::MeshBase::SimplificationContraction::Average);
  }
  if (p.max_error_m > 0) {
    // Open3D's quadric error is a sum of squared distances to the planes merged.
    m = m->SimplifyQuadricDecimation(0, p.max_error_m * p.max_error_m, 1.0);
  }
  m->RemoveDegenerateTriangles();
  m->RemoveUnreferencedVertices();
  core::TriangleMesh out;
  out.source = mesh.source + ", simplified";
  for (const auto& v : m->vertices_) out.vertices.push_back(v.cast<float>());
  for (const auto& t : m->triangles_) out.triangles.push_back(t);
  if (colours && m->vertex_colors_.size() == m->vertices_.size()) {
    for (const auto& c : m->vertex_colors_) out.vertex_colors.push_back(c.cast<float>());
  }
  return out;
}

}  // namespace relume::geometry
