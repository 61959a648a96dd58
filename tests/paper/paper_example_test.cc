#include "orthocal/paper/paper_example.h"

#include <cmath>

#include <Eigen/QR>
#include <gtest/gtest.h>

#include "orthocal/sim/paper_sensor.h"

namespace orthocal::paper {
namespace {

// Built once: the full reproduction with a modest Monte Carlo.
const Reproduction& Shared() {
  static const Reproduction r = Reproduce(200, 1);
  return r;
}

TEST(PaperExample, OneDimensionalPolynomialsAreExact) {
  const Reproduction& r = Shared();
  // On −1, −0.5, 0, 0.5, 1: v1 = √2·x, v2 = (x² − 1/2)/√(7/40). On 0, 0.5, 1: v1 = √6·(x − 1/2).
  EXPECT_NEAR(r.v[0](1, 1), std::sqrt(2.0), 1e-12);
  EXPECT_NEAR(r.v[0](1, 0), 0.0, 1e-12);
  EXPECT_NEAR(r.v[0](2, 0), -0.5 / std::sqrt(0.175), 1e-12);
  EXPECT_NEAR(r.v[0](2, 2), 1.0 / std::sqrt(0.175), 1e-12);
  EXPECT_NEAR(r.v[1](2, 2), 1.0 / std::sqrt(0.175), 1e-12);
  EXPECT_NEAR(r.v[2](1, 0), -0.5 * std::sqrt(6.0), 1e-12);
  EXPECT_NEAR(r.v[2](1, 1), std::sqrt(6.0), 1e-12);
  // The paper's three decimals. √6 = 2.4495 prints as 2.449 or 2.450 depending on rounding.
  EXPECT_NEAR(r.v[0](1, 1), PaperValues::kV1, 5e-4);
  EXPECT_NEAR(r.v[0](2, 0), PaperValues::kV2Constant, 5e-4);
  EXPECT_NEAR(r.v[0](2, 2), PaperValues::kV2Square, 5e-4);
  EXPECT_NEAR(r.v[2](1, 0), PaperValues::kV3Constant, 5e-4);
  EXPECT_NEAR(r.v[2](1, 1), PaperValues::kV3Linear, 1e-3);
  EXPECT_EQ(FormatPolynomial1D(r.v[0].row(2).transpose(), "x1"), "-1.195 + 2.390*x1^2");
}

TEST(PaperExample, GammaSixteenIsTheTensorProduct) {
  const Reproduction& r = Shared();
  // (17): γ16,1 = ε⁽¹⁾₁₁ · ε⁽²⁾₂₀ · ε⁽³⁾₁₀.
  const double expected = std::sqrt(2.0) * (-0.5 / std::sqrt(0.175)) * (-0.5 * std::sqrt(6.0));
  EXPECT_NEAR(r.gamma_16[1], expected, 1e-12);
  EXPECT_NEAR(r.gamma_16[0], 0.0, 1e-12);
  EXPECT_NEAR(r.gamma_16[1], PaperValues::kGamma16_1, 5e-4);
  // The leading coefficient ε⁽¹⁾₁₁ ε⁽²⁾₂₂ ε⁽³⁾₁₁ of x1·x2²·x3.
  EXPECT_NEAR(r.gamma_16[16], std::sqrt(2.0) / std::sqrt(0.175) * std::sqrt(6.0), 1e-11);
}

TEST(PaperExample, InverseBasisOnNoiseFreeRegularPartsGivesThePrintedGamma) {
  const Reproduction& r = Shared();
  EXPECT_NEAR(r.inverse_gamma_16_true_y[0], 0.0, 1e-12);
  EXPECT_NEAR(r.inverse_gamma_16_true_y[1], PaperValues::kInverseGamma16_1, 5e-4);
}

TEST(PaperExample, OriginalDistortionsAreExact) {
  const Reproduction& r = Shared();
  // At x = (1, 1, 1): y1 − x1 = 1.36 · 1.1 − 1, and y3 − x3 = −0.36.
  EXPECT_NEAR(r.original_coordinate_max, 1.36 * 1.1 - 1.0, 1e-15);
  EXPECT_NEAR(r.original_brightness_max, 0.36, 1e-15);
}

TEST(PaperExample, WithoutNoiseThePriorOnlyShrinks) {
  // (14) with a zero prior scales every coefficient by N/(q + N), so the largest error is
  // max|a| · q/(q + N) = 1/76 at q = 1, and zero at q = 0.
  const std::vector<Scenario> s = StandardScenarios();
  EXPECT_NEAR(RunTrial(s[1], 1).coefficient_max, 1.0 / 76.0, 1e-12);
  EXPECT_LT(RunTrial(s[3], 1).coefficient_max, 1e-12);
}

TEST(PaperExample, InverseResidualMatchesAnIndependentLeastSquaresFit) {
  // Noise off, q = 0: the inverse is plain least squares of x on y(n) over the 18 monomials.
  const Eigen::MatrixXd x = sim::PaperLattice();
  const Eigen::MatrixXd y = sim::PaperSensorRegularParts(x);
  Eigen::MatrixXd e(75, 18);
  for (int n = 0; n < 75; ++n) {
    for (int i = 0; i < 18; ++i) {
      const int i1 = i % 3, i2 = (i / 3) % 3, i3 = i / 9;  // rule (3)
      e(n, i) = std::pow(y(n, 0), i1) * std::pow(y(n, 1), i2) * std::pow(y(n, 2), i3);
    }
  }
  const Eigen::MatrixXd a = e.colPivHouseholderQr().solve(x);
  const Eigen::MatrixXd residual = e * a - x;
  const TrialErrors ours = RunTrial(StandardScenarios()[3], 1);
  EXPECT_NEAR(ours.coordinate_max, residual.leftCols(2).cwiseAbs().maxCoeff(), 1e-10);
  EXPECT_NEAR(ours.brightness_max, residual.col(2).cwiseAbs().maxCoeff(), 1e-10);
}

TEST(PaperExample, MonteCarloSupportsOnlyWhatTheNoiseAllows) {
  const Reproduction& r = Shared();
  const MonteCarlo& paper = r.monte_carlo[0];
  ASSERT_EQ(paper.scenario.key, "paper");
  ASSERT_EQ(paper.trials, 200);
  // With σ = 0.04 the x1·x2²·x3 coefficient alone has sd σ·√75/76·γ ≈ 0.038, where γ ≈ 8.3 is
  // its leading basis coefficient: the printed 0.014 is out of reach for nearly every seed.
  EXPECT_LT(paper.coefficient_max.fraction_within_paper, 0.02);
  // In the orthonormal basis each coefficient has sd σ·√75/76 ≈ 0.0046, and the maximum of 54 of
  // them straddles 0.014.
  EXPECT_GT(paper.orthonormal_coefficient_max.median, 0.010);
  EXPECT_LT(paper.orthonormal_coefficient_max.median, 0.020);
  // Noise-free, the brightness residual stays within the printed 0.016.
  EXPECT_LE(r.monte_carlo[1].brightness_max.max, PaperValues::kBrightnessResidual);
}

TEST(PaperExample, CeresAgreesToRounding) {
  const Reproduction& r = Shared();
  EXPECT_TRUE(r.ceres_converged);
  EXPECT_LT(r.ceres_difference_q0, 1e-9 * r.coefficient_scale);
  EXPECT_LT(r.ceres_difference_q1, 1e-9 * r.coefficient_scale);
}

TEST(PaperExample, SameSeedSameNumbers) {
  const TrialErrors a = RunTrial(StandardScenarios()[0], 77);
  const TrialErrors b = RunTrial(StandardScenarios()[0], 77);
  EXPECT_EQ(a.coefficient_max, b.coefficient_max);
  EXPECT_EQ(a.coordinate_max, b.coordinate_max);
  EXPECT_NE(a.coefficient_max, RunTrial(StandardScenarios()[0], 78).coefficient_max);
}

}  // namespace
}  // namespace orthocal::paper
