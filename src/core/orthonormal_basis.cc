#include "orthocal/core/orthonormal_basis.h"

#include <cmath>

#include <Eigen/Cholesky>
#include <Eigen/QR>

#include "orthocal/core/error.h"
#include "orthocal/core/lattice.h"
#include "orthocal/core/monomials.h"

namespace orthocal {
namespace {

// A monomial whose QR pivot is this small relative to its own norm on the points adds nothing
// the earlier terms do not already span: the point set cannot determine it.
constexpr double kSingularPivot = 1e-10;
// Below this relative Cholesky pivot the first pass leaves Cholesky for Householder QR.
constexpr double kCholeskyPivot = 1e-6;

// Γ from the upper-triangular factor of a QR with positive diagonal: u = R^{-T} e.
Eigen::MatrixXd InverseTransposeWithPositiveDiagonal(Eigen::MatrixXd r) {
  for (Eigen::Index i = 0; i < r.rows(); ++i) {
    if (r(i, i) < 0.0) r.row(i) *= -1.0;
  }
  const Eigen::MatrixXd identity = Eigen::MatrixXd::Identity(r.rows(), r.cols());
  return r.triangularView<Eigen::Upper>().solve(identity).transpose();
}

void CheckDegreesAgainstValues(const ExponentSet& exponents,
                               const std::vector<std::vector<double>>& axis_values,
                               const std::vector<std::string>& axis_names, const char* holder) {
  for (int j = 0; j < exponents.dims(); ++j) {
    const int degree = exponents.max_degrees()[j];
    const int distinct = static_cast<int>(axis_values[j].size());
    if (degree >= distinct) {
      throw NumericalFailure(
          "degree " + std::to_string(degree) + " along axis " + AxisName(axis_names, j) +
          " needs at least " + std::to_string(degree + 1) + " distinct values, " + holder + " " +
          std::to_string(distinct) + "; lower the degree or add values along that axis");
    }
  }
}

// (17): γ_i'i = Π_j ε⁽ʲ⁾_{i'_j i_j}; zero unless i ≤ i' componentwise.
Eigen::MatrixXd TensorGamma(const ExponentSet& exponents,
                            const std::vector<OrthonormalPolynomials1D>& factors) {
  const int m = exponents.size();
  const int dims = exponents.dims();
  Eigen::MatrixXd gamma = Eigen::MatrixXd::Zero(m, m);
  for (int row = 0; row < m; ++row) {
    for (int col = 0; col <= row; ++col) {
      double g = 1.0;
      for (int j = 0; j < dims && g != 0.0; ++j) {
        const int ip = exponents.exponent(row, j);
        const int i = exponents.exponent(col, j);
        g = i > ip ? 0.0 : g * factors[j].monomial_coefficients()(ip, i);
      }
      gamma(row, col) = g;
    }
  }
  return gamma;
}

void CheckFinitePoints(const Eigen::MatrixXd& points, const std::vector<std::string>& axis_names) {
  for (Eigen::Index n = 0; n < points.rows(); ++n) {
    for (Eigen::Index j = 0; j < points.cols(); ++j) {
      if (!std::isfinite(points(n, j))) {
        throw InputError("point " + std::to_string(n) + " has a non-finite " +
                         AxisName(axis_names, static_cast<int>(j)) +
                         "; remove it or fix its source");
      }
    }
  }
}

// The reciprocal condition below which one Cholesky step on the marginal start is followed by a
// second: one step leaves orthogonality errors of about eps / rcond.
constexpr double kOneStepRcond = 1e-4;

}  // namespace

OrthonormalBasis OrthonormalBasis::Tensor(const ExponentSet& exponents,
                                          const std::vector<std::vector<double>>& axis_values,
                                          const AxisScaling& scaling,
                                          const std::vector<std::string>& axis_names) {
  const int dims = exponents.dims();
  if (static_cast<int>(axis_values.size()) != dims || scaling.dims() != dims) {
    throw InputError("tensor basis: the lattice has " + std::to_string(axis_values.size()) +
                     " axes and the scaling " + std::to_string(scaling.dims()) +
                     ", the exponent set has " + std::to_string(dims));
  }
  OrthonormalBasis basis;
  basis.exponents_ = exponents;
  basis.scaling_ = scaling;
  basis.is_tensor_ = true;
  basis.total_weight_ = 1.0;
  CheckDegreesAgainstValues(exponents, axis_values, axis_names, "the lattice has");
  for (int j = 0; j < dims; ++j) {
    std::vector<double> t(axis_values[j].size());
    for (size_t n = 0; n < t.size(); ++n) t[n] = scaling.ToUnit(j, axis_values[j][n]);
    basis.factors_.push_back(OrthonormalPolynomials1D::OnPoints(t, exponents.max_degrees()[j], {},
                                                                AxisName(axis_names, j)));
    basis.total_weight_ *= static_cast<double>(t.size());
  }
  // (17): γ_i'i = Π_j ε⁽ʲ⁾_{i'_j i_j}; zero unless i ≤ i' componentwise.
  const int m = exponents.size();
  std::vector<int> axis_start(dims, 0);
  for (int j = 1; j < dims; ++j)
    axis_start[j] = axis_start[j - 1] + exponents.max_degrees()[j - 1] + 1;
  basis.tensor_offsets_.resize(static_cast<size_t>(m) * dims);
  for (int i = 0; i < m; ++i) {
    for (int j = 0; j < dims; ++j)
      basis.tensor_offsets_[i * dims + j] = axis_start[j] + exponents.exponent(i, j);
  }
  basis.gamma_ = TensorGamma(exponents, basis.factors_);
  return basis;
}

OrthonormalBasis OrthonormalBasis::OnPoints(const ExponentSet& exponents,
                                            const Eigen::MatrixXd& points,
                                            const Eigen::VectorXd& weights,
                                            const AxisScaling& scaling,
                                            const std::vector<std::string>& axis_names) {
  const int dims = exponents.dims();
  const int m = exponents.size();
  if (points.cols() != dims || scaling.dims() != dims) {
    throw InputError("orthonormal basis: the points have " + std::to_string(points.cols()) +
                     " coordinates and the scaling " + std::to_string(scaling.dims()) +
                     ", the exponent set has " + std::to_string(dims) + " axes");
  }
  if (weights.size() != 0 && weights.size() != points.rows()) {
    throw InputError("orthonormal basis: " + std::to_string(weights.size()) + " weights for " +
                     std::to_string(points.rows()) + " points");
  }
  for (Eigen::Index n = 0; n < points.rows(); ++n) {
    for (int j = 0; j < dims; ++j) {
      if (!std::isfinite(points(n, j))) {
        throw InputError("point " + std::to_string(n) + " has a non-finite " +
                         AxisName(axis_names, j) + "; remove it or fix its source");
      }
    }
    if (weights.size() && !(std::isfinite(weights[n]) && weights[n] > 0.0)) {
      throw InputError("point " + std::to_string(n) +
                       " has a weight that is not finite and positive");
    }
  }
  if (points.rows() == 0) throw InputError("orthonormal basis: no points");

  // Merge repeated points into one row with their summed weight: same inner product, smaller QR.
  const LatticeStructure lattice = AnalyzeLattice(points);
  CheckDegreesAgainstValues(exponents, lattice.axis_values, axis_names, "the points have");
  const Eigen::Index distinct = lattice.nodes.rows();
  if (distinct < m) {
    throw NumericalFailure(std::to_string(m) + " polynomial terms need at least " +
                           std::to_string(m) + " distinct points, got " + std::to_string(distinct) +
                           "; lower the degrees or add points");
  }
  Eigen::VectorXd node_weight = Eigen::VectorXd::Zero(distinct);
  for (Eigen::Index n = 0; n < points.rows(); ++n) {
    node_weight[lattice.node_of_point[n]] += weights.size() ? weights[n] : 1.0;
  }
  const double total = node_weight.sum();

  // Weighted monomial matrix A, row n = sqrt(w_n / W) e(t_n)ᵀ, so AᵀA = (1/W) Σ w e eᵀ.
  Eigen::MatrixXd a(distinct, m);
  std::vector<double> t(dims), powers(MonomialScratchSize(exponents));
  Eigen::VectorXd e(m);
  for (Eigen::Index n = 0; n < distinct; ++n) {
    for (int j = 0; j < dims; ++j) t[j] = scaling.ToUnit(j, lattice.nodes(n, j));
    EvaluateMonomials(exponents, t.data(), powers.data(), e.data());
    a.row(n) = std::sqrt(node_weight[n] / total) * e.transpose();
  }

  Eigen::MatrixXd gamma;
  // First pass. When A is well conditioned, Cholesky of the Gram matrix AᵀA = LLᵀ gives
  // u = L⁻¹e at a quarter of the cost of Householder QR (CholeskyQR); the second pass below then
  // restores orthogonality to rounding. A pivot under 1e-6 of its column's norm means the
  // squared conditioning could hide a dependent term, so such sets, and any Gram matrix that is
  // not positive definite to rounding, take Householder QR, which also finds the dependent term.
  {
    Eigen::MatrixXd gram = Eigen::MatrixXd::Zero(m, m);
    gram.selfadjointView<Eigen::Lower>().rankUpdate(a.transpose());
    const Eigen::LLT<Eigen::MatrixXd> llt(gram);
    bool well_conditioned = llt.info() == Eigen::Success;
    if (well_conditioned) {
      const Eigen::MatrixXd l = llt.matrixL();
      for (int i = 0; i < m && well_conditioned; ++i) {
        well_conditioned = l(i, i) > kCholeskyPivot * std::sqrt(gram(i, i));
      }
      if (well_conditioned) {
        gamma = l.triangularView<Eigen::Lower>().solve(Eigen::MatrixXd::Identity(m, m));
      }
    }
    if (!well_conditioned) {
      Eigen::HouseholderQR<Eigen::MatrixXd> qr(a);
      const Eigen::MatrixXd r = qr.matrixQR().topRows(m).triangularView<Eigen::Upper>();
      for (int i = 0; i < m; ++i) {
        const double column_norm = a.col(i).norm();
        if (!(std::abs(r(i, i)) > kSingularPivot * column_norm)) {
          throw NumericalFailure(
              "term " + exponents.TermName(i, axis_names) +
              " is linearly dependent on the lower terms on these " + std::to_string(distinct) +
              " distinct points, so the point set is singular for this exponent set; " +
              "lower the degrees or add points that vary along every axis");
        }
      }
      gamma = InverseTransposeWithPositiveDiagonal(r);
    }
  }
  // Second pass: orthonormalise the first pass's values U = AΓᵀ once more, which removes the
  // loss of orthogonality that the conditioning of A caused in the first. U is orthonormal to
  // ~eps·cond(A), so the Cholesky factor of UᵀU = LLᵀ is as good as a second QR at a third of
  // its cost (CholeskyQR on an almost orthonormal matrix); u ← L⁻¹u.
  const Eigen::MatrixXd u = a * gamma.transpose().triangularView<Eigen::Upper>();
  Eigen::MatrixXd gram = Eigen::MatrixXd::Zero(m, m);
  gram.selfadjointView<Eigen::Lower>().rankUpdate(u.transpose());
  const Eigen::LLT<Eigen::MatrixXd> llt(gram);
  if (llt.info() == Eigen::Success) {
    gamma = llt.matrixL().solve(gamma);
  } else {
    // Not positive definite to rounding: the first pass was too far off. QR copes.
    Eigen::HouseholderQR<Eigen::MatrixXd> qr2(u);
    const Eigen::MatrixXd r2 = qr2.matrixQR().topRows(m).triangularView<Eigen::Upper>();
    gamma = InverseTransposeWithPositiveDiagonal(r2) * gamma;
  }

  OrthonormalBasis basis;
  basis.exponents_ = exponents;
  basis.scaling_ = scaling;
  basis.gamma_ = gamma.triangularView<Eigen::Lower>();
  basis.is_tensor_ = false;
  basis.total_weight_ = total;
  return basis;
}

OrthonormalBasis OrthonormalBasis::OnScatteredPoints(
    const ExponentSet& exponents, const Eigen::MatrixXd& points, const AxisScaling& scaling,
    const std::vector<std::string>& axis_names, Eigen::MatrixXd* start, Eigen::MatrixXd* factor) {
  const int dims = exponents.dims();
  const int m = exponents.size();
  const Eigen::Index n = points.rows();
  if (points.cols() != dims || scaling.dims() != dims) {
    throw InputError("orthonormal basis: the points have " + std::to_string(points.cols()) +
                     " coordinates and the scaling " + std::to_string(scaling.dims()) +
                     ", the exponent set has " + std::to_string(dims) + " axes");
  }
  if (n == 0) throw InputError("orthonormal basis: no points");
  CheckFinitePoints(points, axis_names);
  if (n < m) {
    throw NumericalFailure(std::to_string(m) + " polynomial terms need at least " +
                           std::to_string(m) + " points, got " + std::to_string(n) +
                           "; lower the degrees or add points");
  }
  // 1. (17) on the marginals: 1-D polynomials orthonormal on each axis's n coordinates.
  std::vector<OrthonormalPolynomials1D> marginals;
  std::vector<int> axis_start(dims, 0);
  int values_per_point = 0;
  std::vector<std::vector<double>> unit(
      static_cast<size_t>(dims));  // the points on [−1, 1], per axis
  for (int j = 0; j < dims; ++j) {
    std::vector<double>& t = unit[static_cast<size_t>(j)];
    t.resize(static_cast<size_t>(n));
    for (Eigen::Index k = 0; k < n; ++k)
      t[static_cast<size_t>(k)] = scaling.ToUnit(j, points(k, j));
    marginals.push_back(OrthonormalPolynomials1D::OnPoints(t, exponents.max_degrees()[j], {},
                                                           AxisName(axis_names, j)));
    axis_start[j] = values_per_point;
    values_per_point += exponents.max_degrees()[j] + 1;
  }
  Eigen::MatrixXd v(n, m);
  {
    std::vector<double> axis_values(static_cast<size_t>(values_per_point));
    for (Eigen::Index k = 0; k < n; ++k) {
      for (int j = 0; j < dims; ++j)
        marginals[j].Evaluate(unit[static_cast<size_t>(j)][static_cast<size_t>(k)],
                              &axis_values[axis_start[j]]);
      for (int i = 0; i < m; ++i) {
        double value = axis_values[axis_start[0] + exponents.exponent(i, 0)];
        for (int j = 1; j < dims; ++j)
          value *= axis_values[axis_start[j] + exponents.exponent(i, j)];
        v(k, i) = value;
      }
    }
  }
  // 2. One Cholesky step on the Gram matrix of v over the points; a second where it is poorly
  // conditioned; Householder QR where it is singular to rounding (which also names the term).
  const double inv_n = 1.0 / static_cast<double>(n);
  auto gram_of = [&](const Eigen::MatrixXd& values) {
    Eigen::MatrixXd g = Eigen::MatrixXd::Zero(m, m);
    g.selfadjointView<Eigen::Lower>().rankUpdate(values.transpose(), inv_n);
    g.triangularView<Eigen::StrictlyUpper>() = g.transpose();
    return g;
  };
  Eigen::MatrixXd f;  // lower triangular, u = F⁻¹ v
  bool second_step = true;
  {
    const Eigen::MatrixXd g = gram_of(v);
    const Eigen::LLT<Eigen::MatrixXd> llt(g);
    // When the start is nearly orthonormal already (|G − I|_F < 1/2: every eigenvalue of G within
    // 1/2 of 1, so its condition number is below 3), no estimate is needed; otherwise the
    // estimate, which costs a few triangular solves.
    const double off_identity = (g - Eigen::MatrixXd::Identity(m, m)).norm();
    const double rcond = llt.info() != Eigen::Success ? 0.0
                         : off_identity < 0.5         ? 1.0 / 3.0
                                                      : llt.rcond();
    if (rcond > kSingularPivot * kSingularPivot) {
      f = llt.matrixL();
      second_step = !(rcond > kOneStepRcond);
    } else {
      Eigen::HouseholderQR<Eigen::MatrixXd> qr(v * std::sqrt(inv_n));
      const Eigen::MatrixXd r = qr.matrixQR().topRows(m).triangularView<Eigen::Upper>();
      for (int i = 0; i < m; ++i) {
        if (!(std::abs(r(i, i)) > kSingularPivot * std::sqrt(g(i, i)))) {
          throw NumericalFailure("term " + exponents.TermName(i, axis_names) +
                                 " is linearly dependent on the lower terms on these " +
                                 std::to_string(n) +
                                 " points, so the point set is singular for this exponent set; " +
                                 "lower the degrees or add points that vary along every axis");
        }
      }
      f = r.transpose();
      for (int i = 0; i < m; ++i) {
        if (f(i, i) < 0.0) f.col(i) *= -1.0;
      }
    }
  }
  if (second_step) {
    Eigen::MatrixXd u1 = v;  // U = V F⁻ᵀ: a triangular solve from the right
    f.transpose().triangularView<Eigen::Upper>().solveInPlace<Eigen::OnTheRight>(u1);
    const Eigen::LLT<Eigen::MatrixXd> llt2(gram_of(u1));
    if (llt2.info() != Eigen::Success) {
      throw NumericalFailure("the point set is too close to singular for this exponent set (" +
                             std::to_string(m) + " terms on " + std::to_string(n) +
                             " points); lower the degrees or add points");
    }
    f = (f.triangularView<Eigen::Lower>() * Eigen::MatrixXd(llt2.matrixL())).eval();
  }
  OrthonormalBasis basis;
  basis.exponents_ = exponents;
  basis.scaling_ = scaling;
  basis.gamma_ = f.triangularView<Eigen::Lower>().solve(TensorGamma(exponents, marginals));
  basis.gamma_ = basis.gamma_.triangularView<Eigen::Lower>();
  basis.is_tensor_ = false;
  basis.total_weight_ = static_cast<double>(n);
  if (start) *start = std::move(v);
  if (factor) *factor = f.triangularView<Eigen::Lower>();
  return basis;
}

Eigen::VectorXd OrthonormalBasis::EvaluateDerivative(const Eigen::VectorXd& x,
                                                     const MultiIndex& alpha) const {
  const int dims = exponents_.dims();
  std::vector<double> t(static_cast<size_t>(dims));
  double scale = 1.0;
  for (int j = 0; j < dims; ++j) {
    t[static_cast<size_t>(j)] = scaling_.ToUnit(j, x[j]);
    const int a = j < static_cast<int>(alpha.size()) ? alpha[static_cast<size_t>(j)] : 0;
    for (int k = 0; k < a; ++k) scale /= scaling_.half_range()[j];
  }
  Eigen::VectorXd e(size());
  EvaluateMonomialDerivative(exponents_, t.data(), alpha, e.data());
  return gamma_.triangularView<Eigen::Lower>() * (scale * e);
}

int OrthonormalBasis::scratch_size() const {
  return MonomialScratchSize(exponents_) + (is_tensor_ ? 0 : size()) + dims();
}

void OrthonormalBasis::Evaluate(const double* x, double* u, double* scratch) const {
  const int dims = exponents_.dims();
  const int m = exponents_.size();
  double* t = scratch;
  for (int j = 0; j < dims; ++j) t[j] = scaling_.ToUnit(j, x[j]);
  double* work = scratch + dims;
  if (is_tensor_) {
    // u_i'(x) = Π_j v⁽ʲ⁾_{i'_j}(t_j): the 1-D recurrences, then one product per term.
    double* p = work;
    for (int j = 0; j < dims; ++j) {
      factors_[j].Evaluate(t[j], p);
      p += factors_[j].degree() + 1;
    }
    const int* offset = tensor_offsets_.data();
    for (int i = 0; i < m; ++i) {
      double value = work[*offset++];
      for (int j = 1; j < dims; ++j) value *= work[*offset++];
      u[i] = value;
    }
    return;
  }
  double* e = work + MonomialScratchSize(exponents_);
  EvaluateMonomials(exponents_, t, work, e);
  Eigen::Map<const Eigen::VectorXd> e_map(e, m);
  Eigen::Map<Eigen::VectorXd> u_map(u, m);
  u_map.noalias() = gamma_.triangularView<Eigen::Lower>() * e_map;
}

Eigen::VectorXd OrthonormalBasis::Evaluate(const Eigen::VectorXd& x) const {
  Eigen::VectorXd u(size());
  std::vector<double> scratch(scratch_size());
  Evaluate(x.data(), u.data(), scratch.data());
  return u;
}

Eigen::MatrixXd OrthonormalBasis::EvaluateRows(const Eigen::MatrixXd& points) const {
  Eigen::MatrixXd out(points.rows(), size());
  std::vector<double> scratch(scratch_size());
  std::vector<double> x(dims());
  Eigen::VectorXd u(size());
  for (Eigen::Index n = 0; n < points.rows(); ++n) {
    for (int j = 0; j < dims(); ++j) x[j] = points(n, j);
    Evaluate(x.data(), u.data(), scratch.data());
    out.row(n) = u.transpose();
  }
  return out;
}

}  // namespace orthocal
