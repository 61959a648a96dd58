#pragma once
// One-dimensional polynomials v_0 … v_s orthonormal on the edge points of one lattice axis, the
// building blocks of the tensor basis (17):
//
//   Σ_n w_n v_a(t_n) v_b(t_n) = δ_ab,   with Σ_n w_n = 1 (weight 1/N_j for N_j edge points).
//
// They are computed by the discretised Stieltjes procedure, a three-term recurrence
//
//   c_{k+1} v_{k+1}(t) = (t − a_k) v_k(t) − b_k v_{k−1}(t),   v_0 = 1,
//
// with the projections done twice (once more on the result), so orthonormality holds to
// rounding even at high degree. This is stable where Gram–Schmidt on raw monomials is not. The
// monomial form v_i'(t) = Σ_i ε_i'i t^i is returned as well, for the tensor product (17).
//
// Points are in scaled units t ∈ [-1, 1]; see AxisScaling.

#include <string>
#include <vector>

#include <Eigen/Core>

namespace orthocal {

class OrthonormalPolynomials1D {
 public:
  OrthonormalPolynomials1D() = default;
  // Polynomials of degree 0..degree on the points (with optional positive weights, equal when
  // empty). Throws InputError when the points do not have more than `degree` distinct values,
  // naming `axis_name`, or when a point or weight is not finite.
  static OrthonormalPolynomials1D OnPoints(const std::vector<double>& points, int degree,
                                           const std::vector<double>& weights = {},
                                           const std::string& axis_name = "x1");

  int degree() const { return static_cast<int>(a_.size()) - 1; }

  // v_0(t) … v_degree(t) into values[0..degree], by the recurrence. Defined for every t; outside
  // the points' range the polynomials grow like any polynomial does.
  void Evaluate(double t, double* values) const;
  Eigen::VectorXd Evaluate(double t) const;

  // ε: row i' holds the coefficients of v_i' in 1, t, …, t^degree (lower triangular).
  const Eigen::MatrixXd& monomial_coefficients() const { return epsilon_; }

 private:
  std::vector<double> a_;  // a_k, k = 0..degree (a_degree unused by Evaluate)
  std::vector<double> b_;  // b_k, with b_0 = 0
  std::vector<double> c_;  // c_k, the normalisers, with c_0 = 1 / v_0
  Eigen::MatrixXd epsilon_;
};

}  // namespace orthocal
