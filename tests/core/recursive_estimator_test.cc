#include "orthocal/core/recursive_estimator.h"

#include <cmath>

#include <Eigen/Cholesky>
#include <Eigen/LU>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "orthocal/core/lattice.h"
#include "orthocal/core/monomials.h"
#include "orthocal/sim/gaussian_noise.h"
#include "test_support.h"

namespace orthocal {
namespace {

using ::orthocal::testing::CartesianLattice;
using ::orthocal::testing::ErrorOf;
using ::orthocal::testing::RandomAxisValues;
using ::testing::HasSubstr;

// min ‖z − E a‖² + q ‖G a − c0‖² with G = Γ^{-T}, solved through its normal equations.
Eigen::MatrixXd BatchRidge(const Eigen::MatrixXd& e, const Eigen::MatrixXd& z,
                           const Eigen::MatrixXd& gamma, double q, const Eigen::MatrixXd& c0) {
  const Eigen::MatrixXd g = gamma.transpose().inverse();
  const Eigen::MatrixXd lhs = e.transpose() * e + q * g.transpose() * g;
  const Eigen::MatrixXd rhs = e.transpose() * z + q * g.transpose() * c0;
  return lhs.ldlt().solve(rhs);
}

struct EstimatorCase {
  std::vector<std::vector<double>> axis_values;
  Eigen::MatrixXd lattice;
  ExponentSet exponents = ExponentSet::Tensor({3, 2, 1});
  OrthonormalBasis basis;
};

EstimatorCase MakeCase(std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  EstimatorCase s;
  s.axis_values = {
      RandomAxisValues(rng, 6, 0.0, 0.3), RandomAxisValues(rng, 5, 0.0, 0.2), {0.25, 0.5, 1.0}};
  s.lattice = CartesianLattice(s.axis_values);
  s.basis =
      OrthonormalBasis::Tensor(s.exponents, s.axis_values, AxisScaling::FromPoints(s.lattice));
  return s;
}

TEST(RecursiveEstimator, EqualsBatchRidgeWithTheSamePrior) {
  const EstimatorCase s = MakeCase(31);
  const int m = s.exponents.size();
  sim::GaussianNoise noise(7);
  for (int cycles : {1, 3}) {
    for (double q : {0.0, 2.5, 40.0}) {
      Eigen::MatrixXd prior(m, 3);
      for (Eigen::Index i = 0; i < prior.size(); ++i) prior.data()[i] = noise.Normal();
      // r cycles over the lattice, each with its own noise.
      Eigen::MatrixXd x(cycles * s.lattice.rows(), 3), z(x.rows(), 3);
      for (int r = 0; r < cycles; ++r) {
        for (Eigen::Index n = 0; n < s.lattice.rows(); ++n) {
          const Eigen::Index row = r * s.lattice.rows() + n;
          x.row(row) = s.lattice.row(n);
          for (int k = 0; k < 3; ++k)
            z(row, k) = std::sin(3.0 * k + x(row, 0) * 7.0) + noise.Normal();
        }
      }
      RecursiveEstimator estimator(s.basis, 3, q, prior);
      for (Eigen::Index n = 0; n < x.rows(); ++n) {
        const Eigen::VectorXd xn = x.row(n).transpose(), zn = z.row(n).transpose();
        estimator.Add(xn.data(), zn.data());
      }
      const Eigen::MatrixXd a = s.basis.gamma().transpose() * estimator.Coefficients();
      const Eigen::MatrixXd truth = BatchRidge(MonomialMatrix(s.exponents, s.basis.scaling(), x), z,
                                               s.basis.gamma(), q, prior);
      // The normal equations square a condition number of ~10², so ~1e-11 relative.
      EXPECT_LT((a - truth).cwiseAbs().maxCoeff(), 1e-9 * (1.0 + truth.cwiseAbs().maxCoeff()))
          << "cycles " << cycles << " q " << q;
      EXPECT_EQ(estimator.count(), static_cast<double>(x.rows()));
    }
  }
}

TEST(RecursiveEstimator, SpreadAndShrinkageMatchTheory) {
  // ĉ = (Σ u z)/(q + n): for z = y + σξ, E ĉ = n c/(q + n) and sd ĉ_i = σ √n / (q + n).
  const EstimatorCase s = MakeCase(32);
  const int m = s.exponents.size();
  const double sigma = 0.3, q = 10.0;
  const double n = static_cast<double>(s.lattice.rows());
  Eigen::VectorXd c_true = Eigen::VectorXd::LinSpaced(m, 1.0, -1.0);
  const Eigen::MatrixXd u = s.basis.EvaluateRows(s.lattice);
  const Eigen::VectorXd y = u * c_true;
  const int trials = 2000;
  Eigen::MatrixXd estimates(trials, m);
  sim::GaussianNoise noise(99);
  for (int t = 0; t < trials; ++t) {
    RecursiveEstimator estimator(s.basis, 1, q);
    for (Eigen::Index p = 0; p < s.lattice.rows(); ++p) {
      const Eigen::VectorXd xn = s.lattice.row(p).transpose();
      const double zn = y[p] + sigma * noise.Normal();
      estimator.Add(xn.data(), &zn);
    }
    estimates.row(t) = estimator.Coefficients().col(0).transpose();
  }
  const double sd_theory = sigma * std::sqrt(n) / (q + n);
  for (int i = 0; i < m; ++i) {
    const Eigen::VectorXd col = estimates.col(i);
    const double mean = col.mean();
    const double sd = std::sqrt((col.array() - mean).square().sum() / (trials - 1));
    // The mean is within 4.5 standard errors, the sd within 4.5 of its own (≈ sd/√(2·trials)).
    EXPECT_NEAR(mean, c_true[i] * n / (q + n), 4.5 * sd_theory / std::sqrt(trials)) << "term " << i;
    EXPECT_NEAR(sd, sd_theory, 4.5 * sd_theory / std::sqrt(2.0 * trials)) << "term " << i;
  }
}

TEST(RecursiveEstimator, Rejections) {
  const EstimatorCase s = MakeCase(33);
  EXPECT_THAT(ErrorOf([&] { RecursiveEstimator(s.basis, 1, -1.0); }),
              HasSubstr("q must be finite and >= 0"));
  EXPECT_THAT(ErrorOf([&] { RecursiveEstimator(s.basis, 2, 1.0, Eigen::MatrixXd::Zero(3, 2)); }),
              HasSubstr("the prior is 3x2, expected 24x2"));
  EXPECT_THAT(ErrorOf([&] { RecursiveEstimator(s.basis, 0); }), HasSubstr("at least one output"));
  EXPECT_THAT(ErrorOf([&] { RecursiveEstimator(s.basis, 1).Coefficients(); }),
              HasSubstr("nothing to estimate from"));
  // With q > 0 and no data, (14) returns the prior.
  const Eigen::MatrixXd prior = Eigen::MatrixXd::Constant(s.exponents.size(), 1, 0.7);
  EXPECT_LT((RecursiveEstimator(s.basis, 1, 3.0, prior).Coefficients() - prior).norm(), 1e-15);
}

}  // namespace
}  // namespace orthocal
