#pragma once
// A polynomial basis u_0(x) … u_s(x) orthonormal on a weighted point multiset, (4):
//
//   (1/W) Σ_n w_n u(x_n) u(x_n)ᵀ = I,   W = Σ_n w_n,
//
// in triangular form over the scaled monomials e_i(t) of an exponent set (2):
//
//   u_i'(x) = Σ_{i ≤ i'} γ_i'i e_i(t(x)),   t = scaling.ToUnit(x),   γ_i'i' > 0.
//
// Two constructions give the same basis where both apply:
//  * Tensor (17): on a complete orthogonal lattice, γ_i'i = ε⁽¹⁾_{i'1 i1} · … · ε⁽ᵏ⁾_{i'k ik}
//    from 1-D polynomials orthonormal on each axis's edge points. Only k small 1-D problems are
//    solved, and u(x) is evaluated as a product of 1-D recurrences. Any downward-closed
//    exponent set works, not only the box.
//  * General: Householder QR of the weighted monomial matrix, then one re-orthonormalisation of
//    its result (Cholesky of the nearly-identity Gram matrix; "twice is enough"), so that
//    orthonormality holds to rounding even when the monomials are poorly conditioned on the
//    points. Used for incomplete lattices and for the inverse map, whose points ŷ(n) never form
//    an orthogonal lattice.
//
// Both are unique given the order of the terms and γ_i'i' > 0, which is why they agree.

#include <string>
#include <vector>

#include <Eigen/Core>

#include "orthocal/core/axis_scaling.h"
#include "orthocal/core/exponent_set.h"
#include "orthocal/core/orthonormal_polynomials_1d.h"

namespace orthocal {

class OrthonormalBasis {
 public:
  OrthonormalBasis() = default;

  // (17) on the complete lattice axis_values[0] × … × axis_values[k−1] (original units, distinct
  // values). Throws NumericalFailure when a degree is not below the number of values on its axis.
  static OrthonormalBasis Tensor(const ExponentSet& exponents,
                                 const std::vector<std::vector<double>>& axis_values,
                                 const AxisScaling& scaling,
                                 const std::vector<std::string>& axis_names = {});

  // Orthonormal on the points (one per row, original units) with positive weights (all 1 when
  // empty). Throws InputError for a dimension mismatch or non-finite input, and NumericalFailure
  // for fewer distinct points than terms, a degree not below the number of distinct values along
  // its axis, or a point set on which the monomials are linearly dependent (naming the first
  // dependent term).
  static OrthonormalBasis OnPoints(const ExponentSet& exponents, const Eigen::MatrixXd& points,
                                   const Eigen::VectorXd& weights, const AxisScaling& scaling,
                                   const std::vector<std::string>& axis_names = {});

  // The fast general path, for scattered points such as the camera model's u points:
  //  1. the tensor basis (17) of 1-D polynomials orthonormal on each axis's marginal
  //     distribution of the points, v(x) = Π_j v⁽ʲ⁾_{i_j}(t_j), evaluated at every point;
  //  2. one Cholesky step, L Lᵀ = (1/n) Σ_n v(x_n) v(x_n)ᵀ, and u = L⁻¹ v.
  // On a complete lattice v is already orthonormal and L = I; on scattered points it is nearly
  // so, and one step is exact to rounding. When the Gram matrix is poorly conditioned (its
  // reciprocal condition below 1e-4, where one step could leave orthogonality errors above
  // ~1e-12), a second step orthonormalises the result once more, as OnPoints does. Every point
  // has weight 1 and repeated points are not merged. The result equals OnPoints's to rounding
  // (both are the unique triangular orthonormal basis); this path skips OnPoints's merging, its
  // monomial start and its second pass, and hands back what (13) needs in batch form.
  //
  // `start` (optional) receives v at the points (n × size()) and `factor` the lower-triangular F
  // with u = F⁻¹ v, so that Σ_n u(x_n) z_nᵀ = F⁻¹ (Vᵀ Z) and U = V F⁻ᵀ. Throws as OnPoints
  // does.
  static OrthonormalBasis OnScatteredPoints(const ExponentSet& exponents,
                                            const Eigen::MatrixXd& points,
                                            const AxisScaling& scaling,
                                            const std::vector<std::string>& axis_names = {},
                                            Eigen::MatrixXd* start = nullptr,
                                            Eigen::MatrixXd* factor = nullptr);

  // ∂^α u(x) for a multi-index α of derivative orders (in original units), into u[0..size()).
  Eigen::VectorXd EvaluateDerivative(const Eigen::VectorXd& x, const MultiIndex& alpha) const;

  int size() const { return exponents_.size(); }
  int dims() const { return exponents_.dims(); }
  const ExponentSet& exponents() const { return exponents_; }
  const AxisScaling& scaling() const { return scaling_; }
  bool is_tensor() const { return is_tensor_; }
  // W: the total weight the basis is orthonormal on (the number of lattice nodes for Tensor).
  double total_weight() const { return total_weight_; }
  // Γ, row i' = γ_i'·: u_i' in scaled monomials. Lower triangular.
  const Eigen::MatrixXd& gamma() const { return gamma_; }
  // The 1-D factors of a tensor basis (empty for a general basis).
  const std::vector<OrthonormalPolynomials1D>& factors() const { return factors_; }

  // u(x) at a point in original units, into u[0..size()). `scratch` must hold scratch_size()
  // doubles; with it, evaluation allocates nothing. Defined everywhere; outside the points'
  // range the polynomials extrapolate.
  int scratch_size() const;
  void Evaluate(const double* x, double* u, double* scratch) const;
  Eigen::VectorXd Evaluate(const Eigen::VectorXd& x) const;
  // u at every row of `points`: a rows × size() matrix.
  Eigen::MatrixXd EvaluateRows(const Eigen::MatrixXd& points) const;

 private:
  ExponentSet exponents_ = ExponentSet::Tensor({0});
  AxisScaling scaling_;
  Eigen::MatrixXd gamma_;
  std::vector<OrthonormalPolynomials1D> factors_;
  // Tensor path: for term i and axis j, the position of v⁽ʲ⁾_{i_j} in the evaluation scratch.
  std::vector<int> tensor_offsets_;
  bool is_tensor_ = false;
  double total_weight_ = 0.0;
};

}  // namespace orthocal
