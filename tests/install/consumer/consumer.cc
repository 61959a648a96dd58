// Uses the installed orthocal: a 1-D fit of a quadratic, checked against Ceres.
#include <cmath>
#include <cstdio>

#include "orthocal/core/polynomial_fit.h"
#include "orthocal/crosscheck/ceres_polynomial_fit.h"

int main() {
  Eigen::MatrixXd x(7, 1), z(7, 1);
  for (int n = 0; n < 7; ++n) {
    x(n, 0) = n;
    z(n, 0) = 2.0 - 0.5 * n + 0.25 * n * n;
  }
  const auto fit = orthocal::PolynomialFit::Fit(orthocal::ExponentSet::Tensor({2}), x, z);
  const auto ceres = orthocal::FitWithCeres(fit.basis(), x, z);
  const double difference = (fit.map().coefficients() - ceres.coefficients).cwiseAbs().maxCoeff();
  const double at3 = fit.map().Evaluate(Eigen::VectorXd::Constant(1, 3.0))[0];
  std::printf("P(3) = %.12f, |a - a_ceres| = %.1e\n", at3, difference);
  return std::abs(at3 - 2.75) < 1e-9 && difference < 1e-9 ? 0 : 1;
}
