#pragma once
// RadianceField: the interface through which rendering and evaluation ask for the learned
// Lambertian outgoing radiance L_o(x) (method.md Eq. 4). Implementations are immutable once
// published, so a const reference may be used from any thread.

#include <cstddef>

#include <Eigen/Core>

namespace relume::illum {

class RadianceField {
 public:
  virtual ~RadianceField() = default;
  // Writes L_o at world point x_world on a surface with normal n_world, RGB linear. Returns false
  // where the field has no estimate; *L_rgb is then left untouched.
  virtual bool Query(const Eigen::Vector3f& x_world, const Eigen::Vector3f& n_world,
                     Eigen::Vector3f* L_rgb) const = 0;
  virtual size_t MemoryBytes() const = 0;
};

}  // namespace relume::illum
