#pragma once
// DistantRadiance: what a path sees when it reaches the distant region Omega_D, where it stops.
//   FieldRadiance:   the learned field, Eq. 4 at the hit point, HDR-compensated.
//   EnvironmentMap:  the baseline the paper compares against: one equirectangular map of the
//                    field captured at a single point; position is ignored, only the direction
//                    of the ray is looked up.

#include <memory>
#include <vector>

#include <Eigen/Core>

#include "lib/core/radiance_field.h"
#include "lib/geometry/embree_scene.h"
#include "lib/render/emitter_sampler.h"

namespace relume::render {

class DistantRadiance {
 public:
  virtual ~DistantRadiance() = default;
  // Radiance leaving the distant point x_world (normal n_world, facing the ray) back along the
  // ray direction dir_world. False where there is no estimate.
  virtual bool Radiance(const Eigen::Vector3f& x_world, const Eigen::Vector3f& n_world,
                        const Eigen::Vector3f& dir_world, Eigen::Vector3f* L_rgb) const = 0;
};

struct HdrCompensation {
  bool enabled = false;
  float tau_max = 0.95f;
  float alpha_loss = 0.05f;  // tau_max + alpha_loss >= 1
};

class FieldRadiance final : public DistantRadiance {
 public:
  FieldRadiance(std::shared_ptr<const core::RadianceField> field, HdrCompensation hdr)
      : field_(std::move(field)), hdr_(hdr) {}
  bool Radiance(const Eigen::Vector3f& x, const Eigen::Vector3f& n, const Eigen::Vector3f& dir,
                Eigen::Vector3f* L) const override;
  const HdrCompensation& hdr() const { return hdr_; }

 private:
  std::shared_ptr<const core::RadianceField> field_;
  HdrCompensation hdr_;
};

class EnvironmentMap final : public DistantRadiance {
 public:
  // Casts width x width/2 rays from centre_world through the room and queries the field (HDR
  // compensation as given) at each hit. Directions with no estimate are filled from the mean.
  // Texels that see an emitter take its radiance.
  static EnvironmentMap Capture(const geometry::EmbreeScene& room, const DistantRadiance& field,
                                const Eigen::Vector3f& centre_world, int width,
                                const EmitterSampler* emitters = nullptr);
  bool Radiance(const Eigen::Vector3f& x, const Eigen::Vector3f& n, const Eigen::Vector3f& dir,
                Eigen::Vector3f* L) const override;
  size_t MemoryBytes() const { return texels_.size() * sizeof(Eigen::Vector3f); }
  int width() const { return width_; }
  const Eigen::Vector3f& centre() const { return centre_; }

 private:
  int width_ = 0, height_ = 0;
  Eigen::Vector3f centre_ = Eigen::Vector3f::Zero();
  std::vector<Eigen::Vector3f> texels_;
};

}  // namespace relume::render
