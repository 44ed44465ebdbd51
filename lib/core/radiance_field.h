#pragma once
// RadianceField: the interface through which rendering and evaluation ask for the learned
// Lambertian outgoing radiance L_o(x) (method.md Eq. 4). Implementations are immutable once
// published, so a const reference may be used from any thread.

#include <cstddef>

#include <Eigen/Core>

namespace relume::core {

class RadianceField {
 public:
  virtual ~RadianceField() = default;
  // Writes L_o at world point x_world on a surface with normal n_world, RGB linear. Returns false
  // where the field has no estimate; *L_rgb is then left untouched.
  virtual bool Query(const Eigen::Vector3f& x_world, const Eigen::Vector3f& n_world,
                     Eigen::Vector3f* L_rgb) const = 0;
  virtual size_t MemoryBytes() const = 0;

  // HDR compensation (method.md section 4): in each channel where a model's intercept exceeds
  // tau_max the model saturated, and its intercept is replaced by tau_max + alpha_loss. The
  // blend is then affine in alpha_loss, L = A + alpha_loss * B, and both parts are returned so
  // that alpha_loss can be fitted. A field without saturated models returns B = 0.
  virtual bool QueryAffine(const Eigen::Vector3f& x_world, const Eigen::Vector3f& n_world,
                           float /*tau_max*/, Eigen::Vector3f* A, Eigen::Vector3f* B) const {
    B->setZero();
    return Query(x_world, n_world, A);
  }
  // Models with some channel of their intercept above tau_max.
  virtual size_t SaturatedModels(float /*tau_max*/) const { return 0; }
  // Said before many queries (a frame's worth): an implementation may build, once, what makes
  // them cheaper. Thread-safe; the answers are the same either way.
  virtual void PrepareForQueries() const {}
};

}  // namespace relume::core
