#pragma once
// RAII handles for Embree 3. EmbreeDevice installs its error callback at creation, so no Embree
// error goes unseen: each one is recorded and rethrown as EmbreeError by the next checked call.
// Embree types stay inside lib/geometry; callers see plain structs.

#include <cstdint>
#include <memory>
#include <mutex>
#include <stdexcept>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "lib/core/triangle_mesh.h"

struct RTCDeviceTy;
struct RTCSceneTy;

namespace relume::geometry {

class EmbreeError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class EmbreeDevice {
 public:
  explicit EmbreeDevice(const std::string& config = "");
  ~EmbreeDevice();
  EmbreeDevice(const EmbreeDevice&) = delete;
  EmbreeDevice& operator=(const EmbreeDevice&) = delete;
  RTCDeviceTy* get() const { return device_; }
  // Throws the first error recorded since the last check, if any.
  void Check(const char* what) const;

 private:
  static void OnError(void* self, int code, const char* message);
  RTCDeviceTy* device_ = nullptr;
  mutable std::mutex mutex_;
  mutable std::string error_;
};

struct Ray {
  Eigen::Vector3f origin;
  Eigen::Vector3f direction;  // need not be unit: t is in units of |direction|
  float t_near = 0.0f;
  float t_far = 1e30f;
};

struct Hit {
  float t = 0.0f;  // hit at origin + t * direction
  Eigen::Vector3f Ng =
      Eigen::Vector3f::Zero();  // geometric normal, unit, as Embree orients it (not flipped)
  uint32_t geom_id = kNone;
  uint32_t prim_id = kNone;
  float u = 0.0f, v = 0.0f;  // barycentrics of vertices 1 and 2 (triangles)
  static constexpr uint32_t kNone = 0xffffffffu;
  bool valid() const { return geom_id != kNone; }
};

// A committed, immutable scene of triangle meshes. Thread safe for queries.
class EmbreeScene {
 public:
  explicit EmbreeScene(std::shared_ptr<const EmbreeDevice> device);
  ~EmbreeScene();
  EmbreeScene(const EmbreeScene&) = delete;
  EmbreeScene& operator=(const EmbreeScene&) = delete;

  // Returns the geometry id. The mesh is copied into Embree's buffers. Before Commit only.
  uint32_t AddMesh(const core::TriangleMesh& mesh);
  // Analytic spheres (Embree sphere points): exact hits and normals, no tessellation.
  uint32_t AddSpheres(const std::vector<Eigen::Vector4f>& centre_radius);
  void Commit();

  // Closest hits; parallel over the batch, results independent of the thread count.
  void Intersect(const Ray* rays, Hit* hits, size_t n) const;
  // The same hits, on the calling thread only: for callers that already run in parallel over
  // small batches (SampleSurface casts each block of pixels from buffers on its stack).
  void IntersectHere(const Ray* rays, Hit* hits, size_t n) const;
  Hit Intersect(const Ray& ray) const;
  // Any hit within [t_near, t_far].
  bool Occluded(const Ray& ray) const;

  size_t geometry_count() const { return triangle_counts_.size(); }
  // Axis-aligned bounds of everything in the scene (after Commit).
  Eigen::AlignedBox3f Bounds() const;

 private:
  void IntersectPackets(const Ray* rays, Hit* hits, size_t n, size_t first_packet,
                        size_t end_packet) const;
  std::shared_ptr<const EmbreeDevice> device_;
  RTCSceneTy* scene_ = nullptr;
  bool committed_ = false;
  std::vector<size_t> triangle_counts_;
};

}  // namespace relume::geometry
