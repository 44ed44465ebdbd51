#include "lib/core/camera_response.h"

#include <algorithm>
#include <cmath>
#include <sstream>

namespace relume::core {

double SrgbDecode(double v) {
  return v <= 0.04045 ? v / 12.92 : std::pow((v + 0.055) / 1.055, 2.4);
}

double SrgbEncode(double linear) {
  return linear <= 0.0031308 ? 12.92 * linear : 1.055 * std::pow(linear, 1.0 / 2.4) - 0.055;
}

CameraResponse::CameraResponse(Kind kind, double gamma) : kind_(kind), gamma_(gamma) {}

CameraResponse CameraResponse::Srgb() {
  CameraResponse r(Kind::kSrgb, 1.0);
  for (int c = 0; c < 256; ++c) r.to_linear_[c] = static_cast<float>(SrgbDecode(c / 255.0));
  return r;
}

CameraResponse CameraResponse::Linear() {
  CameraResponse r(Kind::kLinear, 1.0);
  for (int c = 0; c < 256; ++c) r.to_linear_[c] = static_cast<float>(c / 255.0);
  return r;
}

CameraResponse CameraResponse::Gamma(double gamma) {
  CameraResponse r(Kind::kGamma, gamma);
  for (int c = 0; c < 256; ++c) r.to_linear_[c] = static_cast<float>(std::pow(c / 255.0, gamma));
  return r;
}

CameraResponse CameraResponse::Table(const std::array<float, 256>& table) {
  CameraResponse r(Kind::kTable, 1.0);
  r.to_linear_ = table;
  return r;
}

uint8_t CameraResponse::ToCode(float linear) const {
  if (!(linear > 0.0f)) return 0;  // also maps NaN to black
  if (linear >= to_linear_[255]) return 255;
  switch (kind_) {
    case Kind::kSrgb:
      return static_cast<uint8_t>(std::lround(std::clamp(SrgbEncode(linear), 0.0, 1.0) * 255.0));
    case Kind::kLinear:
      return static_cast<uint8_t>(std::lround(std::clamp<double>(linear, 0.0, 1.0) * 255.0));
    case Kind::kGamma:
      return static_cast<uint8_t>(std::lround(std::pow(linear, 1.0 / gamma_) * 255.0));
    case Kind::kTable:
      break;
  }
  // Nearest table entry: the table is monotone, so a binary search finds the bracket.
  auto it = std::lower_bound(to_linear_.begin(), to_linear_.end(), linear);
  int hi = static_cast<int>(it - to_linear_.begin());
  int lo = std::max(0, hi - 1);
  return static_cast<uint8_t>(
      std::abs(to_linear_[lo] - linear) <= std::abs(to_linear_[hi] - linear) ? lo : hi);
}

std::string CameraResponse::Describe() const {
  switch (kind_) {
    case Kind::kSrgb:
      return "srgb";
    case Kind::kLinear:
      return "linear";
    case Kind::kGamma: {
      std::ostringstream s;
      s << "gamma " << gamma_;
      return s.str();
    }
    case Kind::kTable:
      return "table";
  }
  return "unknown";
}

}  // namespace relume::core
