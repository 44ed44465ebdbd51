#pragma once
// CameraResponse: the one place where camera code values become linear radiance and back.
// linear = response^-1(code / 255) / exposure. Code 255 is saturated: the true radiance is
// unknown and larger, so callers get a flag, never a guess.

#include <array>
#include <cstdint>
#include <string>

namespace relume::core {

class CameraResponse {
 public:
  enum class Kind : uint8_t { kSrgb, kLinear, kGamma, kTable };

  static CameraResponse Srgb();
  static CameraResponse Linear();
  static CameraResponse Gamma(double gamma);
  // table[code] = linear value of that code, non-decreasing, in [0, 1].
  static CameraResponse Table(const std::array<float, 256>& table);

  Kind kind() const { return kind_; }
  double gamma() const { return gamma_; }
  std::string Describe() const;

  // Linear value of one 8-bit code, before exposure. Precomputed: a table look-up.
  float ToLinear(uint8_t code) const { return to_linear_[code]; }
  // Inverse: linear value (before exposure) to an 8-bit code, rounded, clamped to [0, 255].
  uint8_t ToCode(float linear) const;
  const std::array<float, 256>& table() const { return to_linear_; }

 private:
  CameraResponse(Kind kind, double gamma);
  Kind kind_;
  double gamma_ = 1.0;
  std::array<float, 256> to_linear_{};
};

// sRGB electro-optical transfer (IEC 61966-2-1), value in [0, 1].
double SrgbDecode(double v);
double SrgbEncode(double linear);

}  // namespace relume::core
