#include "lib/render/distant_radiance.h"

#include <cmath>

#include <tbb/parallel_for.h>

namespace relume::render {

bool FieldRadiance::Radiance(const Eigen::Vector3f& x, const Eigen::Vector3f& n,
                             const Eigen::Vector3f& /*dir*/, Eigen::Vector3f* L) const {
  if (!hdr_.enabled) return field_->Query(x, n, L);
  Eigen::Vector3f A, B;
  if (!field_->QueryAffine(x, n, hdr_.tau_max, &A, &B)) return false;
  *L = A + hdr_.alpha_loss * B;
  return true;
}

namespace {
// z up: theta from +z, phi about z from +x.
Eigen::Vector3f Direction(int i, int j, int w, int h) {
  const double phi = 2 * M_PI * (i + 0.5) / w;
  const double theta = M_PI * (j + 0.5) / h;
  return Eigen::Vector3f(static_cast<float>(std::sin(theta) * std::cos(phi)),
                         static_cast<float>(std::sin(theta) * std::sin(phi)),
                         static_cast<float>(std::cos(theta)));
}
}  // namespace

EnvironmentMap EnvironmentMap::Capture(const geometry::EmbreeScene& room,
                                       const DistantRadiance& field, const Eigen::Vector3f& centre,
                                       int width, const EmitterSampler* emitters) {
  EnvironmentMap map;
  map.width_ = std::max(8, width);
  map.height_ = map.width_ / 2;
  map.centre_ = centre;
  map.texels_.assign(static_cast<size_t>(map.width_) * map.height_, Eigen::Vector3f::Constant(NAN));
  tbb::parallel_for(0, map.height_, [&](int j) {
    for (int i = 0; i < map.width_; ++i) {
      geometry::Ray r;
      r.origin = centre;
      r.direction = Direction(i, j, map.width_, map.height_);
      r.t_near = 1e-4f;
      const geometry::Hit h = room.Intersect(r);
      if (!h.valid()) continue;
      const Eigen::Vector3f n = h.Ng.dot(r.direction) > 0 ? -h.Ng : h.Ng;
      Eigen::Vector3f L;
      float pdf = 0;
      if (emitters && emitters->Emits(static_cast<int>(h.prim_id), r.direction, &L, &pdf)) {
        map.texels_[static_cast<size_t>(j) * map.width_ + i] = L;
        continue;
      }
      if (field.Radiance(centre + h.t * r.direction, n, r.direction, &L)) {
        map.texels_[static_cast<size_t>(j) * map.width_ + i] = L;
      }
    }
  });
  Eigen::Vector3f mean = Eigen::Vector3f::Zero();
  size_t count = 0;
  for (const auto& t : map.texels_) {
    if (t.allFinite()) {
      mean += t;
      ++count;
    }
  }
  if (count) mean /= static_cast<float>(count);
  for (auto& t : map.texels_) {
    if (!t.allFinite()) t = mean;
  }
  return map;
}

bool EnvironmentMap::Radiance(const Eigen::Vector3f& /*x*/, const Eigen::Vector3f& /*n*/,
                              const Eigen::Vector3f& dir, Eigen::Vector3f* L) const {
  const Eigen::Vector3f d = dir.normalized();
  if (!d.allFinite() || texels_.empty()) return false;
  double phi = std::atan2(d.y(), d.x());
  if (phi < 0) phi += 2 * M_PI;
  const double theta = std::acos(std::clamp<double>(d.z(), -1.0, 1.0));
  const int i = std::min(width_ - 1, static_cast<int>(phi / (2 * M_PI) * width_));
  const int j = std::min(height_ - 1, static_cast<int>(theta / M_PI * height_));
  *L = texels_[static_cast<size_t>(j) * width_ + i];
  return true;
}

}  // namespace relume::render
