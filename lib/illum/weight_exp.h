#pragma once
// ExpNonPositive: exp(x) for x <= 0, the exponential of the Gaussian weight (Eq. 3/5). One
// definition for double and for GCC vectors of double, so that the lockstep replay
// (model_replay.cpp), which weighs many models' samples at once, agrees to the bit with
// LocalModel::Weight: libm's exp cannot be vectorised, and no vector exp rounds as it does.
//
// Cody-Waite reduction x = k ln2 + r (|r| <= ln2 / 2, k * ln2_hi exact), a degree-7 Taylor
// polynomial (truncation below 6e-9 relative at |r| = ln2 / 2, finer than the float expf it
// replaced), and 2^k written into the exponent bits. Below -708, where 2^k leaves the normal
// range, it returns 0: the weights that learning uses are above 1e-6. Only +, -, * and / are used,
// each correctly rounded, so a vector lane gives the scalar's result as long as the compiler fuses
// nothing (model_replay.cpp is built with -ffp-contract=off).

#include <bit>
#include <cstdint>

namespace relume::illum {

inline double SelectLanes(bool m, double a, double b) {
  return m ? a : b;
}
template <class M, class D>
[[gnu::always_inline]] inline D SelectLanes(M m, D a, D b) {  // GCC vectors
  return m ? a : b;
}

// 2^k from t = x log2(e) + 0x1.8p52, whose low mantissa bits hold k + 2^51: shifted into the
// exponent field they leave k mod 2^12, and the bias makes it 2^k for -1022 <= k <= 1023.
template <class D>
[[gnu::always_inline]] inline D Pow2FromRounded(D t) {
  typedef uint64_t Bits __attribute__((vector_size(sizeof(D))));
  return std::bit_cast<D>((std::bit_cast<Bits>(t) << 52) + (uint64_t{1023} << 52));
}

template <class D>
[[gnu::always_inline]] inline D ExpNonPositive(D x) {
  constexpr double kLog2e = 1.4426950408889634;
  constexpr double kShift = 0x1.8p52;  // adding it rounds to an integer
  constexpr double kLn2Hi = 0x1.62e42feep-1, kLn2Lo = 0x1.a39ef35793c76p-33;
  const D zero = D{};
  const D xc = SelectLanes(x < -708.0, zero - 708.0, x);
  const D t = xc * kLog2e + kShift;
  const D k = t - kShift;
  const D r = (xc - k * kLn2Hi) - k * kLn2Lo;
  // Estrin's scheme: the weight sits on the critical path of every update.
  const D r2 = r * r, r4 = r2 * r2;
  const D p = ((1 + r) + r2 * (1.0 / 2 + r * (1.0 / 6))) +
              r4 * ((1.0 / 24 + r * (1.0 / 120)) + r2 * (1.0 / 720 + r * (1.0 / 5040)));
  return SelectLanes(x < -708.0, zero, p * Pow2FromRounded(t));
}

// The same scheme in single precision, for GCC vectors of float (or float): a degree-6
// polynomial (truncation below 1e-7 relative, as fine as float holds), and 0 below -87, where 2^k
// leaves float's normal range. For weights that need only float's precision, at twice the lanes
// of the double version and without converting to it.
template <class F>
[[gnu::always_inline]] inline F ExpNonPositiveFloat(F x) {
  typedef int32_t Bits __attribute__((vector_size(sizeof(F))));
  constexpr float kLog2e = 1.44269504f;
  constexpr float kShift = 0x1.8p23f;
  constexpr float kLn2Hi = 0x1.62e4p-1f, kLn2Lo = 0x1.7f7d1cp-20f;
  const F zero = F{};
  const F xc = SelectLanes(x < -87.0f, zero - 87.0f, x);
  const F t = xc * kLog2e + kShift;
  const F k = t - kShift;
  const F r = (xc - k * kLn2Hi) - k * kLn2Lo;
  const F r2 = r * r;
  const F p = ((1 + r) + r2 * (0.5f + r * (1.0f / 6))) +
              (r2 * r2) * ((1.0f / 24 + r * (1.0f / 120)) + r2 * (1.0f / 720));
  const F two_k = std::bit_cast<F>((std::bit_cast<Bits>(t) << 23) + (int32_t{127} << 23));
  return SelectLanes(x < -87.0f, zero, p * two_k);
}

}  // namespace relume::illum
