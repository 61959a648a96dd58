#include "orthocal/core/polynomial_map.h"

#include "orthocal/core/error.h"
#include "orthocal/core/monomials.h"

namespace orthocal {

PolynomialMap::PolynomialMap(ExponentSet exponents, AxisScaling scaling,
                             Eigen::MatrixXd coefficients, std::vector<std::string> input_names,
                             std::vector<std::string> output_names)
    : exponents_(std::move(exponents)),
      scaling_(std::move(scaling)),
      coefficients_(std::move(coefficients)),
      input_names_(std::move(input_names)),
      output_names_(std::move(output_names)) {
  if (scaling_.dims() != exponents_.dims()) {
    throw InputError("polynomial map: the scaling has " + std::to_string(scaling_.dims()) +
                     " axes, the exponent set " + std::to_string(exponents_.dims()));
  }
  if (coefficients_.rows() != exponents_.size()) {
    throw InputError("polynomial map: " + std::to_string(coefficients_.rows()) +
                     " coefficient rows for " + std::to_string(exponents_.size()) + " terms");
  }
  if (!coefficients_.allFinite()) throw InputError("polynomial map: a coefficient is not finite");
}

int PolynomialMap::scratch_size() const {
  return MonomialScratchSize(exponents_) + exponents_.size() + exponents_.dims();
}

void PolynomialMap::Evaluate(const double* x, double* y, double* scratch) const {
  const int dims = exponents_.dims();
  const int m = exponents_.size();
  double* t = scratch;
  for (int j = 0; j < dims; ++j) t[j] = scaling_.ToUnit(j, x[j]);
  double* e = scratch + dims + MonomialScratchSize(exponents_);
  EvaluateMonomials(exponents_, t, scratch + dims, e);
  Eigen::Map<const Eigen::VectorXd> e_map(e, m);
  Eigen::Map<Eigen::VectorXd> y_map(y, outputs());
  y_map.noalias() = coefficients_.transpose() * e_map;
}

int PolynomialMap::jacobian_scratch_size() const {
  return 2 * MonomialScratchSize(exponents_) + (1 + exponents_.dims()) * exponents_.size() +
         exponents_.dims();
}

void PolynomialMap::EvaluateWithJacobian(const double* x, double* y, double* jacobian,
                                         double* scratch) const {
  const int dims = exponents_.dims();
  const int m = exponents_.size();
  const int p = outputs();
  double* t = scratch;
  for (int j = 0; j < dims; ++j) t[j] = scaling_.ToUnit(j, x[j]);
  double* powers = scratch + dims;
  double* e = powers + 2 * MonomialScratchSize(exponents_);
  double* de = e + m;
  EvaluateMonomialsWithGradient(exponents_, t, powers, e, de);
  for (int k = 0; k < p; ++k) {
    const double* a = coefficients_.col(k).data();
    double v = 0.0;
    for (int i = 0; i < m; ++i) v += a[i] * e[i];
    y[k] = v;
    for (int j = 0; j < dims; ++j) {
      const double* d = de + j * m;
      double g = 0.0;
      for (int i = 0; i < m; ++i) g += a[i] * d[i];
      jacobian[k * dims + j] = g / scaling_.half_range()[j];
    }
  }
}

Eigen::VectorXd PolynomialMap::Evaluate(const Eigen::VectorXd& x) const {
  Eigen::VectorXd y(outputs());
  std::vector<double> scratch(scratch_size());
  Evaluate(x.data(), y.data(), scratch.data());
  return y;
}

Eigen::MatrixXd PolynomialMap::EvaluateRows(const Eigen::MatrixXd& points) const {
  Eigen::MatrixXd out(points.rows(), outputs());
  std::vector<double> scratch(scratch_size());
  std::vector<double> x(inputs());
  Eigen::VectorXd y(outputs());
  for (Eigen::Index n = 0; n < points.rows(); ++n) {
    for (int j = 0; j < inputs(); ++j) x[j] = points(n, j);
    Evaluate(x.data(), y.data(), scratch.data());
    out.row(n) = y.transpose();
  }
  return out;
}

Eigen::MatrixXd PolynomialMap::OriginalCoefficients() const {
  return ScaledToOriginalMonomials(exponents_, scaling_).transpose() * coefficients_;
}

}  // namespace orthocal
