#pragma once
// Random numbers and hemisphere sampling for the path tracers.
//
// SampleStream is counter-based: the value of dimension d of sample s of pixel p in frame f is a
// hash of (seed, f, p, s, d), not the next draw of a shared state. So the two renders of the
// differential pass (I_R and I_{R+V}) see the same numbers at the same path vertex, whatever
// the other one consumed, and results do not depend on how pixels are split across threads.

#include <cmath>
#include <cstdint>

#include <Eigen/Core>

namespace relume::render {

inline uint64_t SplitMix64(uint64_t x) {
  x += 0x9e3779b97f4a7c15ull;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ull;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebull;
  return x ^ (x >> 31);
}

class SampleStream {
 public:
  SampleStream(uint64_t seed, uint64_t frame, uint64_t pixel, uint64_t sample)
      : key_(SplitMix64(SplitMix64(SplitMix64(seed ^ 0x5bd1e995ull) ^ frame) ^ pixel) ^ sample) {}
  // Uniform in [0, 1).
  float Get(uint32_t dimension) const {
    const uint64_t h = SplitMix64(key_ ^ (0xd6e8feb86659fd93ull * (dimension + 1ull)));
    return static_cast<float>(h >> 40) * 0x1.0p-24f;
  }

 private:
  uint64_t key_;
};

// Dimensions used per path vertex: lobe choice and two for the direction.
constexpr uint32_t kDimsPerBounce = 3;
constexpr uint32_t kPixelDims = 2;  // sub-pixel jitter
inline uint32_t BounceDim(int depth, uint32_t k) {
  return kPixelDims + static_cast<uint32_t>(depth) * kDimsPerBounce + k;
}

// Orthonormal frame with n as local z (Duff et al. 2017, branchless).
struct ShadingFrame {
  Eigen::Vector3f s, t, n;
  explicit ShadingFrame(const Eigen::Vector3f& normal) : n(normal) {
    const float sign = std::copysign(1.0f, n.z());
    const float a = -1.0f / (sign + n.z());
    const float b = n.x() * n.y() * a;
    s = Eigen::Vector3f(1.0f + sign * n.x() * n.x() * a, sign * b, -sign * n.x());
    t = Eigen::Vector3f(b, sign + n.y() * n.y() * a, -n.y());
  }
  Eigen::Vector3f ToWorld(const Eigen::Vector3f& v) const {
    return v.x() * s + v.y() * t + v.z() * n;
  }
  Eigen::Vector3f ToLocal(const Eigen::Vector3f& v) const {
    return Eigen::Vector3f(v.dot(s), v.dot(t), v.dot(n));
  }
};

// Cosine-weighted direction about +z; pdf = cos(theta) / pi.
inline Eigen::Vector3f SampleCosineHemisphere(float u0, float u1) {
  const float r = std::sqrt(u0);
  const float phi = 2.0f * static_cast<float>(M_PI) * u1;
  return Eigen::Vector3f(r * std::cos(phi), r * std::sin(phi),
                         std::sqrt(std::max(0.0f, 1.0f - u0)));
}

inline float Luminance(const Eigen::Vector3f& rgb) {
  return 0.2126f * rgb.x() + 0.7152f * rgb.y() + 0.0722f * rgb.z();
}

}  // namespace relume::render
