#include "orthocal/core/orthonormal_polynomials_1d.h"

#include <cmath>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "test_support.h"

namespace orthocal {
namespace {

using ::orthocal::testing::ErrorOf;
using ::orthocal::testing::RandomAxisValues;
using ::testing::HasSubstr;

// Gram matrix (1/N) Σ v(t_n) v(t_n)ᵀ, brute force.
Eigen::MatrixXd Gram(const OrthonormalPolynomials1D& p, const std::vector<double>& t,
                     const std::vector<double>& w) {
  const int s = p.degree();
  Eigen::MatrixXd g = Eigen::MatrixXd::Zero(s + 1, s + 1);
  double total = 0.0;
  for (size_t n = 0; n < t.size(); ++n) {
    const double weight = w.empty() ? 1.0 : w[n];
    const Eigen::VectorXd v = p.Evaluate(t[n]);
    g += weight * v * v.transpose();
    total += weight;
  }
  return g / total;
}

TEST(OrthonormalPolynomials1D, PaperEdgePointsGiveThePrintedPolynomials) {
  // Five points −1, −0.5, 0, 0.5, 1 with weight 1/5: v1 = x/√(1/2), v2 = (x² − 1/2)/√(7/40).
  const auto p = OrthonormalPolynomials1D::OnPoints({-1.0, -0.5, 0.0, 0.5, 1.0}, 2);
  const Eigen::MatrixXd& e = p.monomial_coefficients();
  EXPECT_NEAR(e(1, 1), std::sqrt(2.0), 1e-14);
  EXPECT_NEAR(e(1, 0), 0.0, 1e-15);
  EXPECT_NEAR(e(2, 2), 1.0 / std::sqrt(0.175), 1e-13);
  EXPECT_NEAR(e(2, 0), -0.5 / std::sqrt(0.175), 1e-13);
  // The paper prints them to three decimals.
  EXPECT_NEAR(e(1, 1), 1.414, 5e-4);
  EXPECT_NEAR(e(2, 0), -1.195, 5e-4);
  EXPECT_NEAR(e(2, 2), 2.390, 5e-4);
}

TEST(OrthonormalPolynomials1D, OrthonormalOnRandomPointsToRounding) {
  std::mt19937_64 rng(11);
  for (int trial = 0; trial < 50; ++trial) {
    const int n = 3 + static_cast<int>(rng() % 30);
    const std::vector<double> t = RandomAxisValues(rng, n, -1.0, 1.0);
    const int degree = static_cast<int>(rng() % std::min(n, 12));
    std::vector<double> w;
    if (trial % 2) {
      std::uniform_real_distribution<double> uniform(0.2, 3.0);
      for (int i = 0; i < n; ++i) w.push_back(uniform(rng));
    }
    const auto p = OrthonormalPolynomials1D::OnPoints(t, degree, w);
    const Eigen::MatrixXd g = Gram(p, t, w);
    // Twice-projected Stieltjes: orthonormal to a few ulps of the Gram entries.
    EXPECT_LT((g - Eigen::MatrixXd::Identity(degree + 1, degree + 1)).cwiseAbs().maxCoeff(), 1e-12)
        << "trial " << trial << ", n " << n << ", degree " << degree;
  }
}

TEST(OrthonormalPolynomials1D, MonomialFormAgreesWithRecurrence) {
  std::mt19937_64 rng(5);
  const std::vector<double> t = RandomAxisValues(rng, 12, -1.0, 1.0);
  const auto p = OrthonormalPolynomials1D::OnPoints(t, 8);
  for (double x : {-1.0, -0.3, 0.0, 0.41, 1.0}) {
    const Eigen::VectorXd v = p.Evaluate(x);
    for (int i = 0; i <= 8; ++i) {
      double horner = 0.0;
      for (int k = 8; k >= 0; --k) horner = horner * x + p.monomial_coefficients()(i, k);
      // Monomial coefficients of degree 8 reach ~10², so agreement is to ~1e-12.
      EXPECT_NEAR(horner, v[i], 1e-11);
    }
  }
  // Leading coefficients are positive, so the basis is unique.
  for (int i = 0; i <= 8; ++i) EXPECT_GT(p.monomial_coefficients()(i, i), 0.0);
}

TEST(OrthonormalPolynomials1D, RejectsDegreeNotBelowDistinctValues) {
  EXPECT_THAT(
      ErrorOf([] {
        OrthonormalPolynomials1D::OnPoints({0.0, 0.5, 1.0, 0.5}, 3, {}, "level");
      }),
      HasSubstr("degree 3 along axis level needs at least 4 distinct values, the lattice has 3"));
  EXPECT_THAT(ErrorOf([] {
                OrthonormalPolynomials1D::OnPoints({0.0, std::nan("")}, 1);
              }),
              HasSubstr("point 1 is not finite"));
  EXPECT_THAT(ErrorOf([] {
                OrthonormalPolynomials1D::OnPoints({0.0, 1.0}, 1, {1.0, -1.0});
              }),
              HasSubstr("weight 1 must be finite and positive"));
  EXPECT_THAT(ErrorOf([] {
                OrthonormalPolynomials1D::OnPoints({0.0, 1.0}, -1);
              }),
              HasSubstr("must be at least 0"));
}

}  // namespace
}  // namespace orthocal
