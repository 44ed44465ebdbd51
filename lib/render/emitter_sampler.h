#pragma once
// EmitterSampler: next-event estimation toward a room's emitters (method.md section 6). A point
// is drawn on an emitter triangle with probability proportional to the triangle's power (area
// times the luminance of its emitter's radiance), uniformly within it, so its area density is
// luminance / total power. Emitters emit on one side, the one their models were seen from. It
// also answers, for a room triangle that a path hit, whether it emits and with what density the
// draw would have chosen that point: what multiple importance sampling needs.
// The local real surfaces' reflectance comes with it: the emitter fit's per-triangle rho.

#include <memory>
#include <vector>

#include <Eigen/Geometry>

#include "lib/core/emitter.h"
#include "lib/core/triangle_mesh.h"

namespace relume::render {

class EmitterSampler {
 public:
  // Throws std::invalid_argument when the set was fitted to a mesh with another triangle count.
  EmitterSampler(const core::TriangleMesh& room, std::shared_ptr<const core::EmitterSet> set);

  bool empty() const { return triangles_.empty(); }
  const core::EmitterSet& set() const { return *set_; }
  const std::shared_ptr<const core::EmitterSet>& shared_set() const { return set_; }

  struct Sample {
    Eigen::Vector3f y, n;  // the point and its emitting normal
    Eigen::Vector3f L;     // radiance towards n's side
    float pdf_area = 0;    // per square metre
  };
  // u0 picks the triangle, (u1, u2) the point in it.
  Sample Draw(float u0, float u1, float u2) const;

  // For a hit on room triangle `triangle` arriving along dir (towards the surface): whether it
  // emits towards the ray, its radiance and the area density Draw gives the point.
  bool Emits(int triangle, const Eigen::Vector3f& dir, Eigen::Vector3f* L, float* pdf_area) const;

  // The reflectance of room triangle `triangle` where the fit knows it; fallback elsewhere.
  Eigen::Vector3f Rho(int triangle, const Eigen::Vector3f& fallback) const;

 private:
  struct Tri {
    Eigen::Vector3f a, e1, e2, n;
    Eigen::Vector3f L;
    float area;
  };
  std::shared_ptr<const core::EmitterSet> set_;
  std::vector<Tri> triangles_;
  std::vector<float> cdf_;             // over triangles_, of power
  std::vector<int32_t> emitter_slot_;  // per room triangle: its index in triangles_, or -1
  float total_power_ = 0;
};

}  // namespace relume::render
