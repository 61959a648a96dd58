#pragma once
// A polynomial map in monomial form, the form a calibration file stores:
//
//   y_k(x) = Σ_i a_ik e_i(t(x)),   t = scaling.ToUnit(x),
//
// one column of coefficients per output component. The coefficients are a = Γᵀ c for a fit's
// orthonormal coefficients c, (5) → (1).

#include <string>
#include <vector>

#include <Eigen/Core>

#include "orthocal/core/axis_scaling.h"
#include "orthocal/core/exponent_set.h"

namespace orthocal {

class PolynomialMap {
 public:
  PolynomialMap() = default;
  // Throws InputError when the sizes disagree or a coefficient is not finite.
  PolynomialMap(ExponentSet exponents, AxisScaling scaling, Eigen::MatrixXd coefficients,
                std::vector<std::string> input_names = {},
                std::vector<std::string> output_names = {});

  int inputs() const { return exponents_.dims(); }
  int outputs() const { return static_cast<int>(coefficients_.cols()); }
  const ExponentSet& exponents() const { return exponents_; }
  const AxisScaling& scaling() const { return scaling_; }
  // size() × outputs(), in scaled monomials.
  const Eigen::MatrixXd& coefficients() const { return coefficients_; }
  const std::vector<std::string>& input_names() const { return input_names_; }
  const std::vector<std::string>& output_names() const { return output_names_; }

  // y(x), x in original units. `scratch` holds scratch_size() doubles.
  int scratch_size() const;
  void Evaluate(const double* x, double* y, double* scratch) const;
  Eigen::VectorXd Evaluate(const Eigen::VectorXd& x) const;
  Eigen::MatrixXd EvaluateRows(const Eigen::MatrixXd& points) const;
  // y(x) and its Jacobian ∂y_k/∂x_j into jacobian[k·inputs() + j]. `scratch` holds
  // jacobian_scratch_size() doubles.
  int jacobian_scratch_size() const;
  void EvaluateWithJacobian(const double* x, double* y, double* jacobian, double* scratch) const;

  // The same polynomial with coefficients of the unscaled monomials x^i (see
  // ScaledToOriginalMonomials for the caveat on conditioning).
  Eigen::MatrixXd OriginalCoefficients() const;

 private:
  ExponentSet exponents_ = ExponentSet::Tensor({0});
  AxisScaling scaling_;
  Eigen::MatrixXd coefficients_;
  std::vector<std::string> input_names_;
  std::vector<std::string> output_names_;
};

}  // namespace orthocal
