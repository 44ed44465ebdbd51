#include "lib/illum/local_model.h"

#include <cmath>

namespace relume::illum {

LocalModel MakeModel(const Eigen::Vector3d& x, const Eigen::Vector3f& n, double b,
                     const RlsParams& rls) {
  LocalModel m;
  m.x_c = x;
  m.N_c = n.normalized();
  // Any orthonormal tangent basis will do: the model is isotropic in its plane. Pick the world axis
  // least aligned with N_c, so the basis is well defined for every normal.
  Eigen::Vector3f a = std::abs(m.N_c.x()) < 0.6f   ? Eigen::Vector3f::UnitX()
                      : std::abs(m.N_c.y()) < 0.6f ? Eigen::Vector3f::UnitY()
                                                   : Eigen::Vector3f::UnitZ();
  m.t_u = (a - a.dot(m.N_c) * m.N_c).normalized();
  m.b = static_cast<float>(b);
  m.rls = PackedRls::Pack(RlsState::Initial(rls));
  return m;
}

}  // namespace relume::illum
