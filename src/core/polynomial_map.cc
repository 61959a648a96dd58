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
