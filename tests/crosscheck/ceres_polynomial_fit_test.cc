#include "orthocal/crosscheck/ceres_polynomial_fit.h"

#include <cmath>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "orthocal/core/polynomial_fit.h"
#include "orthocal/sim/gaussian_noise.h"
#include "test_support.h"

namespace orthocal {
namespace {

using ::orthocal::testing::CartesianLattice;
using ::orthocal::testing::ErrorOf;
using ::testing::HasSubstr;

struct Data {
  Eigen::MatrixXd x, truth, z;
};

// A distorted board seen at four levels, with pixel noise.
Data MakeData(std::uint64_t seed, double sigma) {
  std::vector<double> bx, by;
  for (int i = 0; i < 7; ++i) bx.push_back(0.03 * i);
  for (int i = 0; i < 6; ++i) by.push_back(0.03 * i);
  Data d;
  d.x = CartesianLattice({bx, by, {0.25, 0.5, 0.75, 1.0}});
  d.truth.resize(d.x.rows(), 3);
  for (Eigen::Index n = 0; n < d.x.rows(); ++n) {
    const double u = d.x(n, 0) - 0.09, v = d.x(n, 1) - 0.075, r2 = (u * u + v * v) / 0.02;
    d.truth(n, 0) = 400.0 + 3000.0 * u * (1.0 - 0.2 * r2);
    d.truth(n, 1) = 300.0 + 3000.0 * v * (1.0 - 0.2 * r2);
    d.truth(n, 2) = 250.0 * std::pow(d.x(n, 2), 1.0 / 2.2) * (1.0 - 0.3 * r2);
  }
  d.z = d.truth;
  sim::GaussianNoise noise(seed);
  for (Eigen::Index i = 0; i < d.z.size(); ++i) d.z.data()[i] += sigma * noise.Normal();
  return d;
}

double RelativeDifference(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) {
  return (a - b).cwiseAbs().maxCoeff() / b.cwiseAbs().maxCoeff();
}

TEST(CeresPolynomialFit, AgreesWithTheEstimatorAtQZero) {
  const Data d = MakeData(51, 0.3);
  const ExponentSet e = ExponentSet::Tensor({4, 3, 2});
  const PolynomialFit fit = PolynomialFit::Fit(e, d.x, d.z);
  const CeresFitResult ceres = FitWithCeres(fit.basis(), d.x, d.z);
  EXPECT_TRUE(ceres.converged) << ceres.report;
  EXPECT_LT(RelativeDifference(ceres.coefficients, fit.map().coefficients()), 1e-9);
}

TEST(CeresPolynomialFit, TheQPriorMakesTheSameProblem) {
  const Data d = MakeData(52, 0.3);
  const ExponentSet e = ExponentSet::TotalDegree({4, 4, 2}, 5);
  // Drop every 19th observation: the general path, with a random prior.
  std::vector<Eigen::Index> keep;
  for (Eigen::Index n = 0; n < d.x.rows(); ++n) {
    if (n % 19 != 3) keep.push_back(n);
  }
  Eigen::MatrixXd x(keep.size(), 3), z(keep.size(), 3);
  for (size_t k = 0; k < keep.size(); ++k) {
    x.row(k) = d.x.row(keep[k]);
    z.row(k) = d.z.row(keep[k]);
  }
  sim::GaussianNoise noise(3);
  Eigen::MatrixXd prior(e.size(), 3);
  for (Eigen::Index i = 0; i < prior.size(); ++i) prior.data()[i] = 50.0 * noise.Normal();
  FitOptions options;
  options.q = 7.5;
  options.prior = prior;
  const PolynomialFit fit = PolynomialFit::Fit(e, x, z, options);
  ASSERT_FALSE(fit.basis().is_tensor());
  CeresFitOptions ceres_options;
  ceres_options.q = 7.5;
  ceres_options.prior = prior;
  const CeresFitResult ceres = FitWithCeres(fit.basis(), x, z, ceres_options);
  EXPECT_LT(RelativeDifference(ceres.coefficients, fit.map().coefficients()), 1e-9);
}

TEST(CeresPolynomialFit, RobustLossResistsOutliers) {
  Data d = MakeData(53, 0.1);
  // Every 17th observation is off by 40 px in x, as a mis-detected corner would be.
  for (Eigen::Index n = 0; n < d.z.rows(); n += 17) d.z(n, 0) += 40.0;
  const ExponentSet e = ExponentSet::Tensor({3, 3, 2});
  const PolynomialFit fit = PolynomialFit::Fit(e, d.x, d.z);
  auto error_to_truth = [&](const Eigen::MatrixXd& coefficients) {
    const PolynomialMap map(e, fit.map().scaling(), coefficients);
    return std::sqrt((map.EvaluateRows(d.x).col(0) - d.truth.col(0)).squaredNorm() / d.x.rows());
  };
  const double plain = error_to_truth(fit.map().coefficients());
  for (RobustLoss loss : {RobustLoss::kHuber, RobustLoss::kCauchy}) {
    CeresFitOptions options;
    options.loss = loss;
    options.loss_scale = 1.0;
    const CeresFitResult robust = FitWithCeres(fit.basis(), d.x, d.z, options);
    const double robust_error = error_to_truth(robust.coefficients);
    EXPECT_LT(robust_error, plain / 4.0) << RobustLossName(loss);
  }
}

TEST(CeresPolynomialFit, Rejections) {
  const Data d = MakeData(54, 0.1);
  const PolynomialFit fit = PolynomialFit::Fit(ExponentSet::Tensor({1, 1, 1}), d.x, d.z);
  EXPECT_THAT(ErrorOf([&] { FitWithCeres(fit.basis(), d.x.leftCols(2), d.z); }),
              HasSubstr("expected n x 3 points"));
  Eigen::MatrixXd bad = d.z;
  bad(0, 0) = std::nan("");
  EXPECT_THAT(ErrorOf([&] { FitWithCeres(fit.basis(), d.x, bad); }), HasSubstr("non-finite"));
  CeresFitOptions options;
  options.loss = RobustLoss::kHuber;
  options.loss_scale = 0.0;
  EXPECT_THAT(ErrorOf([&] { FitWithCeres(fit.basis(), d.x, d.z, options); }),
              HasSubstr("loss scale must be positive"));
}

}  // namespace
}  // namespace orthocal
