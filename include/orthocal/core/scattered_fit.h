#pragma once
// Fitting on scattered points: the camera model's hot path (core of orthocal camera
// calibration, run at every alternation).
//
//  * the basis orthonormal on the points, OrthonormalBasis::OnScatteredPoints: (17) on the
//    marginals and one Cholesky step, u = F⁻¹ v;
//  * the accumulator (13) in batch form, b = Σ_n u(x_n) z_nᵀ = F⁻¹ (Vᵀ Z), plus q·ĉ(0);
//  * (14), ĉ = b / (q + n): no matrix is inverted;
//  * optional linear constraints on the fitted polynomial, ∂^α P(x0) = value. In a basis
//    orthonormal on the points, (14) minimises (q + n)·|c − ĉ|² + const, so under A c = d the
//    estimate is the orthogonal projection of ĉ onto the constraint set,
//    c = ĉ − Aᵀ(AAᵀ)⁻¹(Aĉ − d). The camera model fixes its gauge this way.
//
//   ScatteredFit f = FitScattered(ExponentSet::TotalDegree(3, 6), u, pixels, scaling);
//   f.map.Evaluate(x0);

#include <string>
#include <vector>

#include <Eigen/Core>

#include "orthocal/core/axis_scaling.h"
#include "orthocal/core/exponent_set.h"
#include "orthocal/core/orthonormal_basis.h"
#include "orthocal/core/polynomial_map.h"

namespace orthocal {

// ∂^α P(point) = value; α holds a derivative order per input (empty or zeros: the value).
struct PointConstraint {
  Eigen::VectorXd point;
  MultiIndex derivative;
  double value = 0;
};

struct ScatteredFitOptions {
  double q = 0;           // M(0) = qI, the prior's weight in observations
  Eigen::MatrixXd prior;  // ĉ(0), terms × components; empty: zero
  // Per output component (empty: none).
  std::vector<std::vector<PointConstraint>> constraints;
  // Per output component (empty: none): rows R over the monomial coefficients a with R a = 0,
  // e.g. a structure imposed on the higher-degree terms.
  std::vector<Eigen::MatrixXd> monomial_constraints;
  bool values = false;  // also return U, the basis at every point
  std::vector<std::string> input_names, output_names;
};

struct ScatteredFit {
  OrthonormalBasis basis;
  Eigen::MatrixXd coefficients;  // ĉ, terms × components (constrained where asked)
  PolynomialMap map;             // a = Γᵀĉ
  Eigen::MatrixXd residuals;     // z − P̂(x_n), one row per point
  Eigen::MatrixXd values;        // u(x_n), n × terms (with options.values)
  // Per component: the constraints' rows A in the orthonormal basis (r × terms), for
  // leverages under the constraints: H = U (I − Aᵀ(AAᵀ)⁻¹A) Uᵀ / (q + n).
  std::vector<Eigen::MatrixXd> constraint_rows;
  double q = 0;
};

// Throws InputError for mismatched sizes and non-finite values, and NumericalFailure for a point
// set that OnScatteredPoints cannot make a basis on and for constraints that are linearly
// dependent on these terms.
ScatteredFit FitScattered(const ExponentSet& exponents, const Eigen::MatrixXd& x,
                          const Eigen::MatrixXd& z, const AxisScaling& scaling,
                          const ScatteredFitOptions& options = {});

// The studentised residuals of a fit made with options.values: each residual over its own
// spread under the constraints, e_nk / sqrt(1 − h_nk), with the leverage
// h_nk = (|u_n|² − u_n Aₖᵀ(AₖAₖᵀ)⁻¹Aₖ u_nᵀ) / (q + n); 0 where h_nk reaches 1 (a point that alone
// determines a term). n × components, as fit.residuals. The outlier tests divide them by their
// MAD σ (robust_statistics.h).
Eigen::MatrixXd StudentisedResiduals(const ScatteredFit& fit);

}  // namespace orthocal
