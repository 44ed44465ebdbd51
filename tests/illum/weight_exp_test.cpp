#include "lib/illum/weight_exp.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <iostream>
#include <limits>

#include <gtest/gtest.h>

namespace relume::illum {
namespace {

typedef float F4 __attribute__((vector_size(16)));

// Both exponentials against libm's, in long double, over their whole range: relative error within
// what each claims, 0 past the bottom of its range, NaN kept.
TEST(WeightExp, BothPrecisionsMatchLibmOverTheirRange) {
  double worst_d = 0, worst_f = 0;
  for (int i = 0; i <= 200000; ++i) {
    const double x = -87.0 * i / 200000.0;
    const long double want = std::exp(static_cast<long double>(x));
    worst_d = std::max(worst_d, static_cast<double>(std::abs(ExpNonPositive(x) - want) / want));
    const float xf = static_cast<float>(x);
    const long double want_f = std::exp(static_cast<long double>(xf));
    worst_f =
        std::max(worst_f, static_cast<double>(std::abs(ExpNonPositiveFloat(xf) - want_f) / want_f));
  }
  EXPECT_LT(worst_d, 1e-8);
  EXPECT_LT(worst_f, 4e-7);  // a few float ulps
  std::cout << "worst relative error: double " << worst_d << ", float " << worst_f << "\n";
  EXPECT_EQ(ExpNonPositive(0.0), 1.0);
  EXPECT_EQ(ExpNonPositiveFloat(0.0f), 1.0f);
  EXPECT_EQ(ExpNonPositive(-709.0), 0.0);
  EXPECT_EQ(ExpNonPositiveFloat(-88.0f), 0.0f);
  EXPECT_EQ(ExpNonPositiveFloat(-std::numeric_limits<float>::infinity()), 0.0f);
  EXPECT_TRUE(std::isnan(ExpNonPositiveFloat(std::numeric_limits<float>::quiet_NaN())));
}

// A vector lane gives the scalar's result, to the bit.
TEST(WeightExp, FloatVectorLanesEqualTheScalar) {
  for (int i = 0; i < 8000; ++i) {
    float x[4];
    for (int l = 0; l < 4; ++l) x[l] = -0.0029f * static_cast<float>(i * 4 + l);
    F4 v;
    std::memcpy(&v, x, sizeof(v));
    const F4 e = ExpNonPositiveFloat(v);
    for (int l = 0; l < 4; ++l) ASSERT_EQ(e[l], ExpNonPositiveFloat(x[l])) << x[l];
  }
}

}  // namespace
}  // namespace relume::illum
