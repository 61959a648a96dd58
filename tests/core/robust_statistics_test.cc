#include "orthocal/core/robust_statistics.h"

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include <gtest/gtest.h>

namespace orthocal {
namespace {

// The medians by sorting, the definition.
double SortedMedian(std::vector<double> v, bool upper) {
  std::sort(v.begin(), v.end());
  const size_t h = v.size() / 2;
  return upper || v.size() % 2 == 1 ? v[h] : 0.5 * (v[h - 1] + v[h]);
}

TEST(RobustStatistics, MediansAgreeWithSorting) {
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(-3, 7);
  for (int n = 1; n <= 40; ++n) {
    std::vector<double> v(static_cast<size_t>(n));
    for (double& x : v) x = u(rng);
    EXPECT_EQ(Median(v), SortedMedian(v, false)) << n;
    EXPECT_EQ(UpperMedian(v), SortedMedian(v, true)) << n;
  }
  EXPECT_EQ(Median({}), 0.0);
  EXPECT_EQ(UpperMedian({}), 0.0);
  EXPECT_EQ(Median({1, 2, 3, 10}), 2.5);
  EXPECT_EQ(UpperMedian({1, 2, 3, 10}), 3.0);
}

TEST(RobustStatistics, MadSigmaOfNormalNoiseIsItsSigma) {
  // 100 000 normal draws of σ 0.7: the MAD estimate's standard error is about 1.1 σ / √n.
  std::mt19937_64 rng(11);
  std::normal_distribution<double> normal(0.0, 0.7);
  std::vector<double> v(100000);
  for (double& x : v) x = normal(rng);
  EXPECT_NEAR(MadSigma(v), 0.7, 5 * 1.1 * 0.7 / std::sqrt(1e5));
  // Shifted by 5: MadSpread about the centre is unchanged, MadSigma about zero is not.
  for (double& x : v) x += 5;
  EXPECT_NEAR(MadSpread(v, 5.0), 0.7, 5 * 1.1 * 0.7 / std::sqrt(1e5));
  EXPECT_GT(MadSigma(v), 6.0);
}

TEST(RobustStatistics, MadSigmaIgnoresAFewGrossValues) {
  std::vector<double> v = {-1, 1, -1, 1, -1, 1, -1, 1, -1, 1};
  EXPECT_EQ(MadSigma(v), kMadToSigma);
  v[0] = 1e9;  // one gross outlier moves the upper median not at all
  EXPECT_EQ(MadSigma(v), kMadToSigma);
  EXPECT_EQ(MadSigma({}), 0.0);
}

}  // namespace
}  // namespace orthocal
