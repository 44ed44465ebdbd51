#pragma once
// ArScene: the real room mesh and the virtual objects, as the differential path tracer sees them.
//
// Two Embree scenes share nothing but the room's triangles: the real room alone (for I_R) and
// the room with the objects (for I_{R+V}). The local region Omega_L is the objects' joint
// bounding box, scaled about its centre by (1 + local_margin); every real surface point outside
// it belongs to the distant region Omega_D, where paths stop and query the learned radiance.
// Virtual objects are shaded with per-corner normals averaged over faces within a crease angle
// of each other, so a tessellated sphere reflects like a sphere while a cube keeps its edges.

#include <memory>
#include <vector>

#include <Eigen/Geometry>

#include "lib/core/triangle_mesh.h"
#include "lib/geometry/embree_scene.h"
#include "lib/render/bsdf.h"
#include "lib/render/virtual_scene.h"

namespace relume::render {

struct SurfaceHit {
  bool valid = false;
  float t = 0;
  Eigen::Vector3f x_world;
  Eigen::Vector3f Ng;  // geometric normal, facing the incoming ray
  Eigen::Vector3f Ns;  // shading normal, same hemisphere as Ng
  int object = -1;     // index of the virtual object; -1 for the real room
  int triangle = -1;   // the room mesh's triangle, for a room hit
  bool is_virtual() const { return object >= 0; }
};

class ArScene {
 public:
  ArScene(std::shared_ptr<const core::TriangleMesh> room_world,
          const std::vector<core::VirtualObject>& objects, double local_margin = 0.1,
          double crease_angle_deg = 60.0);

  // Closest hit, in the room with the objects (with_virtual) or in the room alone.
  SurfaceHit Trace(const geometry::Ray& ray, bool with_virtual) const;
  // Anything between ray.t_near and ray.t_far, in the same two rooms.
  bool Occluded(const geometry::Ray& ray, bool with_virtual) const;
  bool IsLocal(const Eigen::Vector3f& x_world) const {
    return has_virtual() && local_box_.contains(x_world);
  }
  const Eigen::AlignedBox3f& local_box() const { return local_box_; }
  bool has_virtual() const { return !objects_.empty(); }
  bool any_specular() const { return any_specular_; }
  const core::Material& material(int object) const { return objects_[object].material; }
  const std::string& object_name(int object) const { return objects_[object].name; }
  size_t object_count() const { return objects_.size(); }
  const geometry::EmbreeScene& room() const { return *room_; }
  const core::TriangleMesh& room_mesh() const { return *room_mesh_; }

 private:
  struct Object {
    std::string name;
    core::Material material;
    std::vector<Eigen::Vector3f> corner_normals;  // 3 per triangle, world frame
  };
  SurfaceHit Read(const geometry::Ray& ray, const geometry::Hit& h) const;

  std::shared_ptr<const geometry::EmbreeDevice> device_;
  std::shared_ptr<const core::TriangleMesh> room_mesh_;
  std::unique_ptr<geometry::EmbreeScene> room_, combined_;
  std::vector<Object> objects_;
  Eigen::AlignedBox3f local_box_;
  bool any_specular_ = false;
};

// Per-corner normals of a mesh: for each triangle corner, the area-weighted mean of the normals
// of the faces at that vertex within crease_angle of this face.
std::vector<Eigen::Vector3f> CornerNormals(const core::TriangleMesh& mesh, double crease_angle_deg);

}  // namespace relume::render
