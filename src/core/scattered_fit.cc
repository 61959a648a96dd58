#include "orthocal/core/scattered_fit.h"

#include <cmath>

#include <Eigen/Cholesky>

#include "orthocal/core/error.h"

namespace orthocal {

ScatteredFit FitScattered(const ExponentSet& exponents, const Eigen::MatrixXd& x,
                          const Eigen::MatrixXd& z, const AxisScaling& scaling,
                          const ScatteredFitOptions& options) {
  if (z.rows() != x.rows()) {
    throw InputError("fit: " + std::to_string(x.rows()) + " points but " +
                     std::to_string(z.rows()) + " measurements");
  }
  if (z.cols() < 1) throw InputError("fit: the measurements have no components");
  if (!z.allFinite())
    throw InputError("fit: a measurement is not finite; remove it or fix its source");
  if (!(std::isfinite(options.q) && options.q >= 0))
    throw InputError("fit: q must be finite and >= 0");
  const int p = static_cast<int>(z.cols());
  const int m = exponents.size();
  if (!options.constraints.empty() && static_cast<int>(options.constraints.size()) != p) {
    throw InputError(
        "fit: constraints are given per component: " + std::to_string(options.constraints.size()) +
        " lists for " + std::to_string(p) + " components");
  }
  ScatteredFit fit;
  fit.q = options.q;
  Eigen::MatrixXd v, f;
  fit.basis =
      OrthonormalBasis::OnScatteredPoints(exponents, x, scaling, options.input_names, &v, &f);
  // (13) in batch form, then (14).
  Eigen::MatrixXd b = f.triangularView<Eigen::Lower>().solve(v.transpose() * z);
  if (options.prior.size() != 0) {
    if (options.prior.rows() != m || options.prior.cols() != p)
      throw InputError("fit: the prior must be terms x components");
    b += options.q * options.prior;
  }
  const double denominator = options.q + static_cast<double>(x.rows());
  fit.coefficients = b / denominator;
  // Constraints: the projection of ĉ onto A c = d, per component.
  fit.constraint_rows.resize(static_cast<size_t>(p));
  if (!options.monomial_constraints.empty() &&
      static_cast<int>(options.monomial_constraints.size()) != p) {
    throw InputError("fit: monomial constraints are given per component");
  }
  for (int k = 0; k < p; ++k) {
    const std::vector<PointConstraint> none;
    const std::vector<PointConstraint>& list =
        options.constraints.empty() ? none : options.constraints[static_cast<size_t>(k)];
    const Eigen::MatrixXd structure = options.monomial_constraints.empty()
                                          ? Eigen::MatrixXd(0, m)
                                          : options.monomial_constraints[static_cast<size_t>(k)];
    if (structure.cols() != m)
      throw InputError("fit: a monomial constraint has the wrong number of terms");
    const Eigen::Index rows = static_cast<Eigen::Index>(list.size()) + structure.rows();
    if (rows == 0) continue;
    Eigen::MatrixXd a(rows, m);
    Eigen::VectorXd d = Eigen::VectorXd::Zero(rows);
    for (size_t r = 0; r < list.size(); ++r) {
      if (list[r].point.size() != exponents.dims())
        throw InputError("fit: a constraint's point has the wrong dimension");
      a.row(static_cast<Eigen::Index>(r)) =
          fit.basis.EvaluateDerivative(list[r].point, list[r].derivative).transpose();
      d[static_cast<Eigen::Index>(r)] = list[r].value;
    }
    // R a = R Γᵀ c: the rows in the orthonormal coefficients.
    if (structure.rows() > 0)
      a.bottomRows(structure.rows()) = structure * fit.basis.gamma().transpose();
    for (Eigen::Index r = 0; r < rows;
         ++r) {  // unit rows: the rank test does not depend on their scales
      const double norm = a.row(r).norm();
      if (norm > 0) a.row(r) /= norm, d[r] /= norm;
    }
    const Eigen::LLT<Eigen::MatrixXd> aat(a * a.transpose());
    if (aat.info() != Eigen::Success || aat.rcond() < 1e-14) {
      throw NumericalFailure(
          "fit: the constraints on " +
          (k < static_cast<int>(options.output_names.size()) ? options.output_names[k]
                                                             : "a component") +
          " are not independent on these terms; raise the degrees or drop a constraint");
    }
    const Eigen::VectorXd c = fit.coefficients.col(k);
    fit.coefficients.col(k) = c - a.transpose() * aat.solve(a * c - d);
    fit.constraint_rows[static_cast<size_t>(k)] = a;
  }
  fit.map = PolynomialMap(exponents, scaling, fit.basis.gamma().transpose() * fit.coefficients,
                          options.input_names, options.output_names);
  // Residuals through the start basis: U c = V (F⁻ᵀ c).
  const Eigen::MatrixXd w = f.transpose().triangularView<Eigen::Upper>().solve(fit.coefficients);
  fit.residuals = z - v * w;
  if (options.values) {
    fit.values = v;  // U = V F⁻ᵀ: a triangular solve from the right
    f.transpose().triangularView<Eigen::Upper>().solveInPlace<Eigen::OnTheRight>(fit.values);
  }
  return fit;
}

Eigen::MatrixXd StudentisedResiduals(const ScatteredFit& fit) {
  const double denominator = fit.q + static_cast<double>(fit.residuals.rows());
  Eigen::MatrixXd student(fit.residuals.rows(), fit.residuals.cols());
  for (Eigen::Index c = 0; c < fit.residuals.cols(); ++c) {
    const Eigen::MatrixXd& a = fit.constraint_rows[static_cast<size_t>(c)];
    const Eigen::MatrixXd ua = fit.values * a.transpose();
    const Eigen::MatrixXd w = (a * a.transpose()).ldlt().solve(ua.transpose());
    for (Eigen::Index i = 0; i < student.rows(); ++i) {
      const double h = (fit.values.row(i).squaredNorm() - ua.row(i).dot(w.col(i))) / denominator;
      student(i, c) = h < 1 - 1e-12 ? fit.residuals(i, c) / std::sqrt(1 - h) : 0.0;
    }
  }
  return student;
}

}  // namespace orthocal
