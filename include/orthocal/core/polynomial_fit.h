#pragma once
// Fitting a polynomial to observations with the orthonormal recursive estimator, with
// diagnostics: the forward fit y(x) of the paper, and the inverse fit x(y) (conclusion 3).
//
// Fit() chooses the basis from the observed points:
//  * a complete orthogonal lattice, every node observed the same number of times r: the tensor
//    basis (17) on the axis values, and (14) with n = rN;
//  * anything else (a missing corner, an extra repeat, scattered points): the basis is
//    orthonormalised on the observed multiset itself, so that M(n) = (q + n)I still holds exactly
//    and (14) stays the exact ridge solution.
//
// Diagnostics per output component, for the n observations:
//  * residuals z − P̂(x), their RMS and maximum;
//  * leave-one-out residuals in closed form, e_n / (1 − h_n) with the leverage
//    h_n = ‖u(x_n)‖² / (q + n), equal to refitting without observation n in the same basis with
//    the same q (and, at q = 0, to any refit);
//  * the noise estimate σ̂² = RSS / (n − tr H), tr H = m·n / (q + n);
//  * the prediction standard deviation at any x, σ̂·√n·‖u(x)‖ / (q + n), the sampling spread of
//    P̂(x) due to the noise.
//
//   PolynomialFit fit = PolynomialFit::Fit(ExponentSet::Tensor({2, 2, 1}), x, z, {.q = 1});
//   fit.map().Evaluate(x0);                      // P̂(x0), monomial form
//   fit.diagnostics()[0].loo_rms;                // first component

#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "orthocal/core/exponent_set.h"
#include "orthocal/core/orthonormal_basis.h"
#include "orthocal/core/polynomial_map.h"

namespace orthocal {

enum class BasisPath {
  kAuto,     // tensor on a complete lattice, general otherwise
  kTensor,   // tensor; InputError if the points are not a complete lattice
  kGeneral,  // general orthonormalisation even on a complete lattice
};

struct FitOptions {
  // M(0) = qI: the weight of the prior ĉ(0), in units of observations. 0 = plain least squares.
  double q = 0.0;
  // ĉ(0) in the fit's orthonormal basis, terms × components; empty means zero.
  Eigen::MatrixXd prior;
  BasisPath path = BasisPath::kAuto;
  // Fixed input scaling; when empty, the bounding box of the points maps to [-1, 1].
  std::optional<AxisScaling> scaling;
  std::vector<std::string> input_names;   // for messages and term names (default x1, x2, …)
  std::vector<std::string> output_names;  // (default z1, z2, …)
};

struct ComponentDiagnostics {
  std::string name;
  double rms = 0.0;
  double max_abs = 0.0;
  // Infinite when some observation has leverage 1 (the fit interpolates it).
  double loo_rms = 0.0;
  double loo_max_abs = 0.0;
  // σ̂; nullopt when n ≤ tr H, i.e. the fit has no residual degrees of freedom.
  std::optional<double> noise_sigma;
};

class PolynomialFit {
 public:
  // Fits every column of z (n × p, one observation per row) over x (n × k). Throws InputError
  // for mismatched sizes and non-finite values (naming the observation and component), and
  // NumericalFailure for fewer points than terms and anything the basis cannot be built on (see
  // OrthonormalBasis).
  static PolynomialFit Fit(const ExponentSet& exponents, const Eigen::MatrixXd& x,
                           const Eigen::MatrixXd& z, const FitOptions& options = {});

  const OrthonormalBasis& basis() const { return basis_; }
  // ĉ, terms × components.
  const Eigen::MatrixXd& orthonormal_coefficients() const { return c_; }
  // P̂ in monomial form, a = Γᵀĉ.
  const PolynomialMap& map() const { return map_; }
  double q() const { return q_; }
  int observations() const { return static_cast<int>(residuals_.rows()); }
  // Distinct points, and r for a complete lattice (0 otherwise).
  int nodes() const { return nodes_; }
  int cycles() const { return cycles_; }

  Eigen::MatrixXd Predict(const Eigen::MatrixXd& x) const { return map_.EvaluateRows(x); }
  // Per component, at x (original units).
  Eigen::VectorXd PredictionStddev(const Eigen::VectorXd& x) const;

  const Eigen::MatrixXd& residuals() const { return residuals_; }
  const Eigen::MatrixXd& loo_residuals() const { return loo_residuals_; }
  const Eigen::VectorXd& leverages() const { return leverages_; }
  const std::vector<ComponentDiagnostics>& diagnostics() const { return diagnostics_; }

 private:
  OrthonormalBasis basis_;
  Eigen::MatrixXd c_;
  PolynomialMap map_;
  double q_ = 0.0;
  int nodes_ = 0;
  int cycles_ = 0;
  Eigen::MatrixXd residuals_;
  Eigen::MatrixXd loo_residuals_;
  Eigen::VectorXd leverages_;
  std::vector<ComponentDiagnostics> diagnostics_;
};

// The inverse fit of conclusion 3: a polynomial x(y) whose basis is orthonormalised on the
// forward fit's estimates of the regular parts, ŷ(n) = P̂(x(n)), fitted to the known x(n) by
// (15)/(16). x holds the forward fit's inputs, one per row; inverse_exponents has one axis per
// forward output. Input names default to the forward fit's output names and vice versa.
PolynomialFit FitInverse(const PolynomialFit& forward, const Eigen::MatrixXd& x,
                         const ExponentSet& inverse_exponents, FitOptions options = {});

}  // namespace orthocal
