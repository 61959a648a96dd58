#include "orthocal/sim/gaussian_noise.h"

#include <cmath>
#include <vector>

#include <gtest/gtest.h>

namespace orthocal::sim {
namespace {

TEST(GaussianNoise, SameSeedSameStream) {
  GaussianNoise a(17), b(17), c(18);
  bool differs = false;
  for (int i = 0; i < 1000; ++i) {
    const double va = a.Normal();
    EXPECT_EQ(va, b.Normal());
    differs = differs || va != c.Normal();
  }
  EXPECT_TRUE(differs);
}

TEST(GaussianNoise, MomentsAreStandardNormal) {
  GaussianNoise g(5);
  const int n = 200000;
  double sum = 0.0, sum2 = 0.0, sum4 = 0.0;
  int beyond2 = 0;
  for (int i = 0; i < n; ++i) {
    const double v = g.Normal();
    sum += v;
    sum2 += v * v;
    sum4 += v * v * v * v;
    beyond2 += std::abs(v) > 2.0;
  }
  // Standard errors: mean 1/√n ≈ 0.0022, variance √(2/n) ≈ 0.0032, kurtosis √(96/n) ≈ 0.022.
  EXPECT_NEAR(sum / n, 0.0, 0.01);
  EXPECT_NEAR(sum2 / n, 1.0, 0.015);
  EXPECT_NEAR(sum4 / n, 3.0, 0.1);
  // P(|ξ| > 2) = 0.0455, standard error ≈ 0.00047.
  EXPECT_NEAR(static_cast<double>(beyond2) / n, 0.0455, 0.0025);
}

TEST(GaussianNoise, UniformStaysInTheUnitInterval) {
  GaussianNoise g(9);
  double lo = 1.0, hi = 0.0;
  for (int i = 0; i < 100000; ++i) {
    const double u = g.Uniform();
    lo = std::min(lo, u);
    hi = std::max(hi, u);
  }
  EXPECT_GE(lo, 0.0);
  EXPECT_LT(hi, 1.0);
  EXPECT_LT(lo, 1e-3);
  EXPECT_GT(hi, 1.0 - 1e-3);
}

}  // namespace
}  // namespace orthocal::sim
