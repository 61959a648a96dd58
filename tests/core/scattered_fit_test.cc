#include "orthocal/core/scattered_fit.h"

#include <cmath>
#include <random>

#include <Eigen/LU>
#include <Eigen/QR>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "orthocal/core/error.h"
#include "orthocal/core/monomials.h"
#include "test_support.h"

namespace orthocal {
namespace {

using ::orthocal::testing::ErrorOf;
using ::testing::HasSubstr;

// Scattered points in a disc (no lattice), values of a smooth non-polynomial map plus noise.
struct Data {
  Eigen::MatrixXd x, z;
  AxisScaling scaling;
};

Data Scattered(int n, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> uniform(-1, 1);
  std::normal_distribution<double> noise(0, 0.01);
  Data d;
  d.x.resize(n, 3);
  d.z.resize(n, 2);
  for (int i = 0; i < n; ++i) {
    double a, b;
    do a = uniform(rng), b = uniform(rng);
    while (a * a + b * b > 1);
    const double level = (i % 3) * 0.5;
    d.x.row(i) << 0.4 * a, 0.3 * b, level;
    d.z.row(i) << 400 + 380 * a * (1 - 0.2 * (a * a + b * b)) + 3 * level + noise(rng),
        300 + 381 * b * std::exp(-0.1 * a) + noise(rng);
  }
  d.scaling = AxisScaling::FromPoints(d.x);
  return d;
}

TEST(FitScattered, IsTheLeastSquaresFitOfTheSamePolynomial) {
  const Data d = Scattered(600, 1);
  const ExponentSet e = ExponentSet::TotalDegree({6, 6, 2}, 6);
  const ScatteredFit f = FitScattered(e, d.x, d.z, d.scaling);
  // Brute force: Householder QR on the scaled monomials.
  const Eigen::MatrixXd a = MonomialMatrix(e, d.scaling, d.x);
  const Eigen::MatrixXd qr = a.householderQr().solve(d.z);
  EXPECT_LT((f.map.coefficients() - qr).cwiseAbs().maxCoeff(), 1e-7 * qr.cwiseAbs().maxCoeff());
  EXPECT_LT((f.residuals - (d.z - a * qr)).cwiseAbs().maxCoeff(), 1e-9);
  // The basis is orthonormal on the points: UᵀU = n I.
  ScatteredFitOptions o;
  o.values = true;
  const ScatteredFit v = FitScattered(e, d.x, d.z, d.scaling, o);
  const Eigen::MatrixXd gram = v.values.transpose() * v.values / 600.0;
  EXPECT_LT((gram - Eigen::MatrixXd::Identity(e.size(), e.size())).cwiseAbs().maxCoeff(), 1e-12);
}

TEST(FitScattered, ConstraintsHoldAndTheRestIsTheConstrainedLeastSquares) {
  const Data d = Scattered(500, 2);
  const ExponentSet e = ExponentSet::TotalDegree({5, 5, 1}, 5);
  ScatteredFitOptions o;
  const Eigen::Vector3d x0(0, 0, 1);
  o.constraints = {{{x0, {0, 0, 0}, 401.5}}, {{x0, {0, 0, 0}, 299.0}, {x0, {1, 0, 0}, 0.0}}};
  const ScatteredFit f = FitScattered(e, d.x, d.z, d.scaling, o);
  EXPECT_NEAR(f.map.Evaluate(x0)[0], 401.5, 1e-9);
  EXPECT_NEAR(f.map.Evaluate(x0)[1], 299.0, 1e-9);
  double y[2], jac[6];
  std::vector<double> scratch(static_cast<size_t>(f.map.jacobian_scratch_size()));
  f.map.EvaluateWithJacobian(x0.data(), y, jac, scratch.data());
  EXPECT_NEAR(jac[3], 0.0, 1e-9);  // ∂y/∂u1
  // Brute force for the y component: least squares under two equality constraints, by the
  // null space of the constraint rows in the monomials.
  const Eigen::MatrixXd a = MonomialMatrix(e, d.scaling, d.x);
  const int m = e.size();
  Eigen::MatrixXd c(2, m);
  c.row(0) = MonomialMatrix(e, d.scaling, x0.transpose());
  const double h = 1e-6;
  const Eigen::MatrixXd plus = MonomialMatrix(e, d.scaling, Eigen::RowVector3d(h, 0, 1));
  const Eigen::MatrixXd minus = MonomialMatrix(e, d.scaling, Eigen::RowVector3d(-h, 0, 1));
  c.row(1) = (plus - minus) / (2 * h);
  Eigen::Vector2d rhs(299.0, 0.0);
  const Eigen::VectorXd particular = c.completeOrthogonalDecomposition().solve(rhs);
  Eigen::FullPivLU<Eigen::MatrixXd> lu(c);
  const Eigen::MatrixXd null = lu.kernel();
  const Eigen::VectorXd w = (a * null).householderQr().solve(d.z.col(1) - a * particular);
  const Eigen::VectorXd brute = particular + null * w;
  const Eigen::VectorXd fitted = a * f.map.coefficients().col(1), expected = a * brute;
  EXPECT_LT((fitted - expected).cwiseAbs().maxCoeff(), 1e-6);
}

TEST(FitScattered, MonomialConstraintsRemoveTerms) {
  const Data d = Scattered(300, 3);
  const ExponentSet e = ExponentSet::TotalDegree({3, 3, 0}, 3);
  Eigen::MatrixXd x = d.x;
  x.col(2).setZero();
  const AxisScaling s = AxisScaling::FromPoints(x);
  // Every cubic coefficient zero: the fit is the quadratic one.
  Eigen::MatrixXd r = Eigen::MatrixXd::Zero(0, e.size());
  for (int i = 0; i < e.size(); ++i) {
    if (e.exponent(i, 0) + e.exponent(i, 1) == 3) {
      r.conservativeResize(r.rows() + 1, Eigen::NoChange);
      r.row(r.rows() - 1).setZero();
      r(r.rows() - 1, i) = 1;
    }
  }
  ScatteredFitOptions o;
  o.monomial_constraints = {r, r};
  const ScatteredFit f = FitScattered(e, x, d.z, s, o);
  const ScatteredFit quadratic = FitScattered(ExponentSet::TotalDegree({2, 2, 0}, 2), x, d.z, s);
  EXPECT_LT((f.residuals - quadratic.residuals).cwiseAbs().maxCoeff(), 1e-8);
}

TEST(FitScattered, RefusesWhatThePointsCannotSupport) {
  const Data d = Scattered(8, 4);
  EXPECT_THAT(ErrorOf([&] {
                FitScattered(ExponentSet::TotalDegree({4, 4, 2}, 4), d.x, d.z, d.scaling);
              }),
              HasSubstr("need at least"));
  Eigen::MatrixXd bad = d.z;
  bad(2, 1) = NAN;
  EXPECT_THAT(ErrorOf([&] {
                FitScattered(ExponentSet::TotalDegree({1, 1, 0}, 1), d.x, bad, d.scaling);
              }),
              HasSubstr("not finite"));
  // Points on a line cannot carry a second variable.
  Data line = Scattered(50, 5);
  line.x.col(1) = line.x.col(0);
  line.x.col(2).setZero();
  line.scaling = AxisScaling::FromPoints(line.x);
  EXPECT_THAT(ErrorOf([&] {
                FitScattered(ExponentSet::TotalDegree({2, 2, 0}, 2), line.x, line.z, line.scaling);
              }),
              HasSubstr("singular"));
}

}  // namespace
}  // namespace orthocal
