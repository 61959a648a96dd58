#include "orthocal/core/polynomial_fit.h"

#include <cmath>
#include <limits>

#include "orthocal/core/error.h"
#include "orthocal/core/lattice.h"
#include "orthocal/core/recursive_estimator.h"

namespace orthocal {
namespace {

// A leverage this close to 1 means the observation alone determines its fitted value.
constexpr double kUnitLeverage = 1e-12;

std::string OutputName(const std::vector<std::string>& names, int k) {
  if (k < static_cast<int>(names.size()) && !names[k].empty()) return names[k];
  return "z" + std::to_string(k + 1);
}

}  // namespace

PolynomialFit PolynomialFit::Fit(const ExponentSet& exponents, const Eigen::MatrixXd& x,
                                 const Eigen::MatrixXd& z, const FitOptions& options) {
  if (x.cols() != exponents.dims()) {
    throw InputError("fit: the points have " + std::to_string(x.cols()) +
                     " coordinates, the exponent set has " + std::to_string(exponents.dims()) +
                     " axes");
  }
  if (z.rows() != x.rows()) {
    throw InputError("fit: " + std::to_string(x.rows()) + " points but " +
                     std::to_string(z.rows()) + " measurements");
  }
  if (z.cols() < 1) throw InputError("fit: the measurements have no components");
  if (x.rows() < exponents.size()) {
    throw NumericalFailure(std::to_string(exponents.size()) + " polynomial terms need at least " +
                           std::to_string(exponents.size()) + " points, got " +
                           std::to_string(x.rows()) + "; lower the degrees or add points");
  }
  for (Eigen::Index n = 0; n < x.rows(); ++n) {
    for (Eigen::Index j = 0; j < x.cols(); ++j) {
      if (!std::isfinite(x(n, j))) {
        throw InputError("fit: point " + std::to_string(n) + " has a non-finite " +
                         AxisName(options.input_names, static_cast<int>(j)) +
                         "; remove it or fix its source");
      }
    }
    for (Eigen::Index k = 0; k < z.cols(); ++k) {
      if (!std::isfinite(z(n, k))) {
        throw InputError("fit: measurement " + std::to_string(n) + " has a non-finite " +
                         OutputName(options.output_names, static_cast<int>(k)) +
                         "; remove it or fix its source");
      }
    }
  }

  const LatticeStructure lattice = AnalyzeLattice(x);
  const AxisScaling scaling = options.scaling ? *options.scaling : AxisScaling::FromPoints(x);
  PolynomialFit fit;
  fit.q_ = options.q;
  fit.nodes_ = static_cast<int>(lattice.nodes.rows());
  fit.cycles_ = lattice.cycles;
  if (options.path == BasisPath::kTensor && !lattice.complete) {
    throw InputError("fit: the tensor basis needs a complete lattice with every node observed " +
                     std::string("equally often; these points are not one (use the general path)"));
  }
  if (lattice.complete && options.path != BasisPath::kGeneral) {
    fit.basis_ =
        OrthonormalBasis::Tensor(exponents, lattice.axis_values, scaling, options.input_names);
  } else {
    fit.basis_ =
        OrthonormalBasis::OnPoints(exponents, x, Eigen::VectorXd(), scaling, options.input_names);
  }

  const int p = static_cast<int>(z.cols());
  const int k = exponents.dims();
  const int m = exponents.size();
  RecursiveEstimator estimator(fit.basis_, p, options.q, options.prior);
  Eigen::VectorXd xn(k), zn(p);
  for (Eigen::Index n = 0; n < x.rows(); ++n) {
    xn = x.row(n).transpose();
    zn = z.row(n).transpose();
    estimator.Add(xn.data(), zn.data());  // (13)
  }
  fit.c_ = estimator.Coefficients();  // (14)

  std::vector<std::string> output_names(p);
  for (int c = 0; c < p; ++c) output_names[c] = OutputName(options.output_names, c);
  fit.map_ = PolynomialMap(exponents, scaling, fit.basis_.gamma().transpose() * fit.c_,
                           options.input_names, output_names);

  // Residuals and leverages, one observation at a time (no n × m matrix is formed).
  const double denominator = options.q + static_cast<double>(x.rows());
  fit.residuals_.resize(x.rows(), p);
  fit.loo_residuals_.resize(x.rows(), p);
  fit.leverages_.resize(x.rows());
  std::vector<double> scratch(fit.basis_.scratch_size());
  Eigen::VectorXd u(m);
  for (Eigen::Index n = 0; n < x.rows(); ++n) {
    xn = x.row(n).transpose();
    fit.basis_.Evaluate(xn.data(), u.data(), scratch.data());
    const Eigen::VectorXd residual = z.row(n).transpose() - fit.c_.transpose() * u;
    const double h = u.squaredNorm() / denominator;
    fit.leverages_[n] = h;
    fit.residuals_.row(n) = residual.transpose();
    if (h < 1.0 - kUnitLeverage) {
      fit.loo_residuals_.row(n) = (residual / (1.0 - h)).transpose();
    } else {
      fit.loo_residuals_.row(n).setConstant(std::numeric_limits<double>::infinity());
    }
  }
  const double n_obs = static_cast<double>(x.rows());
  const double dof = n_obs - static_cast<double>(m) * n_obs / denominator;
  for (int c = 0; c < p; ++c) {
    ComponentDiagnostics d;
    d.name = output_names[c];
    const double rss = fit.residuals_.col(c).squaredNorm();
    d.rms = std::sqrt(rss / n_obs);
    d.max_abs = fit.residuals_.col(c).cwiseAbs().maxCoeff();
    d.loo_rms = std::sqrt(fit.loo_residuals_.col(c).squaredNorm() / n_obs);
    d.loo_max_abs = fit.loo_residuals_.col(c).cwiseAbs().maxCoeff();
    if (dof > 1e-9 * n_obs) d.noise_sigma = std::sqrt(rss / dof);
    fit.diagnostics_.push_back(d);
  }
  return fit;
}

Eigen::VectorXd PolynomialFit::PredictionStddev(const Eigen::VectorXd& x) const {
  const double n = static_cast<double>(observations());
  const double spread = std::sqrt(n) * basis_.Evaluate(x).norm() / (q_ + n);
  Eigen::VectorXd sd(static_cast<Eigen::Index>(diagnostics_.size()));
  for (size_t c = 0; c < diagnostics_.size(); ++c) {
    sd[static_cast<Eigen::Index>(c)] = diagnostics_[c].noise_sigma
                                           ? *diagnostics_[c].noise_sigma * spread
                                           : std::numeric_limits<double>::infinity();
  }
  return sd;
}

PolynomialFit FitInverse(const PolynomialFit& forward, const Eigen::MatrixXd& x,
                         const ExponentSet& inverse_exponents, FitOptions options) {
  if (inverse_exponents.dims() != forward.map().outputs()) {
    throw InputError("inverse fit: the exponent set has " +
                     std::to_string(inverse_exponents.dims()) + " axes, the forward map " +
                     std::to_string(forward.map().outputs()) + " outputs");
  }
  if (options.input_names.empty()) options.input_names = forward.map().output_names();
  if (options.output_names.empty()) options.output_names = forward.map().input_names();
  const Eigen::MatrixXd y_hat = forward.Predict(x);  // ŷ(n) = P̂(x(n))
  return PolynomialFit::Fit(inverse_exponents, y_hat, x, options);
}

}  // namespace orthocal
