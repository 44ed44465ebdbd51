#include "lib/render/ar_scene.h"

#include <cmath>
#include <map>
#include <stdexcept>

namespace relume::render {

std::vector<Eigen::Vector3f> CornerNormals(const core::TriangleMesh& mesh,
                                           double crease_angle_deg) {
  const size_t n = mesh.triangles.size();
  std::vector<Eigen::Vector3f> face(n);  // area-weighted (unnormalised cross product)
  for (size_t i = 0; i < n; ++i) {
    const auto& t = mesh.triangles[i];
    face[i] = (mesh.vertices[t[1]] - mesh.vertices[t[0]])
                  .cross(mesh.vertices[t[2]] - mesh.vertices[t[0]]);
  }
  // Faces around each position: welded by exact coordinates, so split vertices still smooth.
  std::map<std::tuple<float, float, float>, std::vector<uint32_t>> around;
  for (size_t i = 0; i < n; ++i) {
    for (int k = 0; k < 3; ++k) {
      const auto& v = mesh.vertices[mesh.triangles[i][k]];
      around[{v.x(), v.y(), v.z()}].push_back(static_cast<uint32_t>(i));
    }
  }
  const float cos_crease = static_cast<float>(std::cos(crease_angle_deg * M_PI / 180.0));
  std::vector<Eigen::Vector3f> out(3 * n);
  for (size_t i = 0; i < n; ++i) {
    const Eigen::Vector3f fi = face[i].normalized();
    for (int k = 0; k < 3; ++k) {
      const auto& v = mesh.vertices[mesh.triangles[i][k]];
      Eigen::Vector3f acc = Eigen::Vector3f::Zero();
      for (uint32_t j : around[{v.x(), v.y(), v.z()}]) {
        if (face[j].normalized().dot(fi) >= cos_crease) acc += face[j];
      }
      out[3 * i + k] = acc.norm() > 0 ? acc.normalized() : fi;
    }
  }
  return out;
}

ArScene::ArScene(std::shared_ptr<const core::TriangleMesh> room_world,
                 const std::vector<core::VirtualObject>& objects, double local_margin,
                 double crease_angle_deg)
    : device_(std::make_shared<geometry::EmbreeDevice>()), room_mesh_(std::move(room_world)) {
  if (!room_mesh_ || room_mesh_->triangles.empty()) {
    throw std::invalid_argument("ArScene: the room mesh has no triangles");
  }
  if (!(local_margin >= 0)) throw std::invalid_argument("ArScene: local_margin must be >= 0");
  room_ = std::make_unique<geometry::EmbreeScene>(device_);
  room_->AddMesh(*room_mesh_);
  room_->Commit();
  combined_ = std::make_unique<geometry::EmbreeScene>(device_);
  combined_->AddMesh(*room_mesh_);
  local_box_.setEmpty();
  for (const core::VirtualObject& o : objects) {
    if (!o.mesh || o.mesh->triangles.empty()) {
      throw std::invalid_argument("ArScene: virtual object '" + o.name + "' has no triangles");
    }
    const core::TriangleMesh world = WorldMesh(o);
    for (const auto& v : world.vertices) {
      if (!v.allFinite()) {
        throw std::invalid_argument("ArScene: virtual object '" + o.name +
                                    "' has a non-finite vertex");
      }
      local_box_.extend(v);
    }
    combined_->AddMesh(world);
    objects_.push_back({o.name, o.material, CornerNormals(world, crease_angle_deg)});
    any_specular_ = any_specular_ || o.material.HasSpecular();
  }
  combined_->Commit();
  if (!local_box_.isEmpty()) {
    const Eigen::Vector3f c = local_box_.center();
    const Eigen::Vector3f h = 0.5f * local_box_.sizes() * static_cast<float>(1.0 + local_margin);
    local_box_ = Eigen::AlignedBox3f(c - h, c + h);
  }
}

SurfaceHit ArScene::Read(const geometry::Ray& ray, const geometry::Hit& h) const {
  SurfaceHit s;
  if (!h.valid()) return s;
  s.valid = true;
  s.t = h.t;
  s.x_world = ray.origin + h.t * ray.direction;
  s.Ng = h.Ng.dot(ray.direction) > 0 ? -h.Ng : h.Ng;
  s.object = static_cast<int>(h.geom_id) - 1;
  if (s.object >= 0) {
    const auto& cn = objects_[s.object].corner_normals;
    const size_t b = 3 * static_cast<size_t>(h.prim_id);
    Eigen::Vector3f ns = (1 - h.u - h.v) * cn[b] + h.u * cn[b + 1] + h.v * cn[b + 2];
    ns.normalize();
    if (!ns.allFinite()) ns = s.Ng;
    s.Ns = ns.dot(s.Ng) < 0 ? -ns : ns;
  } else {
    s.Ns = s.Ng;
    s.triangle = static_cast<int>(h.prim_id);
  }
  return s;
}

bool ArScene::Occluded(const geometry::Ray& ray, bool with_virtual) const {
  return (with_virtual ? *combined_ : *room_).Occluded(ray);
}

SurfaceHit ArScene::Trace(const geometry::Ray& ray, bool with_virtual) const {
  const geometry::EmbreeScene& scene = with_virtual ? *combined_ : *room_;
  return Read(ray, scene.Intersect(ray));
}

}  // namespace relume::render
