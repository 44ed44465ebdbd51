#include "lib/render/emitter_sampler.h"

#include <algorithm>
#include <stdexcept>

#include "lib/render/sampling.h"

namespace relume::render {

EmitterSampler::EmitterSampler(const core::TriangleMesh& room,
                               std::shared_ptr<const core::EmitterSet> set)
    : set_(std::move(set)) {
  if (!set_) set_ = std::make_shared<const core::EmitterSet>();
  if (!set_->triangle_emitter.empty() && set_->triangle_emitter.size() != room.triangles.size()) {
    throw std::invalid_argument(
        "the emitters were fitted to a mesh of " + std::to_string(set_->triangle_emitter.size()) +
        " triangles, this room has " + std::to_string(room.triangles.size()));
  }
  emitter_slot_.assign(room.triangles.size(), -1);
  for (const core::Emitter& em : set_->emitters) {
    if (!(Luminance(em.radiance_rgb) > 0)) continue;
    for (uint32_t t : em.triangles) {
      const Eigen::Vector3i& f = room.triangles[t];
      Tri tri;
      tri.a = room.vertices[f[0]];
      tri.e1 = room.vertices[f[1]] - tri.a;
      tri.e2 = room.vertices[f[2]] - tri.a;
      const Eigen::Vector3f c = tri.e1.cross(tri.e2);
      tri.area = 0.5f * c.norm();
      if (!(tri.area > 0)) continue;
      tri.n = c.normalized();
      if (tri.n.dot(em.normal_world) < 0) tri.n = -tri.n;
      tri.L = em.radiance_rgb;
      emitter_slot_[t] = static_cast<int32_t>(triangles_.size());
      total_power_ += tri.area * Luminance(tri.L);
      cdf_.push_back(total_power_);
      triangles_.push_back(tri);
    }
  }
}

EmitterSampler::Sample EmitterSampler::Draw(float u0, float u1, float u2) const {
  const float target = u0 * total_power_;
  size_t k = static_cast<size_t>(std::upper_bound(cdf_.begin(), cdf_.end(), target) - cdf_.begin());
  k = std::min(k, triangles_.size() - 1);
  const Tri& t = triangles_[k];
  if (u1 + u2 > 1) u1 = 1 - u1, u2 = 1 - u2;
  Sample s;
  s.y = t.a + u1 * t.e1 + u2 * t.e2;
  s.n = t.n;
  s.L = t.L;
  s.pdf_area = Luminance(t.L) / total_power_;
  return s;
}

bool EmitterSampler::Emits(int triangle, const Eigen::Vector3f& dir, Eigen::Vector3f* L,
                           float* pdf_area) const {
  if (triangle < 0 || static_cast<size_t>(triangle) >= emitter_slot_.size()) return false;
  const int32_t k = emitter_slot_[triangle];
  if (k < 0) return false;
  const Tri& t = triangles_[k];
  if (t.n.dot(dir) >= 0) return false;  // seen from behind
  *L = t.L;
  *pdf_area = Luminance(t.L) / total_power_;
  return true;
}

Eigen::Vector3f EmitterSampler::Rho(int triangle, const Eigen::Vector3f& fallback) const {
  if (triangle < 0 || static_cast<size_t>(triangle) >= set_->triangle_rho.size()) return fallback;
  const Eigen::Vector3f& r = set_->triangle_rho[triangle];
  return r.allFinite() ? r : fallback;
}

}  // namespace relume::render
