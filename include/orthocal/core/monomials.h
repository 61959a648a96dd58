#pragma once
// Evaluation of the monomial vector e(t) of (2) at a scaled point, and the change of variables
// between scaled and original monomials.

#include <vector>

#include <Eigen/Core>

#include "orthocal/core/axis_scaling.h"
#include "orthocal/core/exponent_set.h"

namespace orthocal {

// Writes e_i(t) = Π_j t_j^{i_j} for every term into out[0..size). `powers` is scratch of at
// least MonomialScratchSize(exponents) doubles. x_j^0 = 1 even for t_j = 0, as (3) requires.
void EvaluateMonomials(const ExponentSet& exponents, const double* t, double* powers, double* out);
int MonomialScratchSize(const ExponentSet& exponents);

// e_i(t) into e[0..size) and ∂e_i/∂t_j into gradient[j·size + i]. `powers` is scratch of at least
// 2·MonomialScratchSize(exponents) doubles.
void EvaluateMonomialsWithGradient(const ExponentSet& exponents, const double* t, double* powers,
                                   double* e, double* gradient);

// ∂^α e_i(t) = Π_j i_j!/(i_j − α_j)! · t_j^(i_j − α_j) (0 where i_j < α_j), for one multi-index
// α of derivative orders, into out[0..size). For constraints and checks, not hot paths.
void EvaluateMonomialDerivative(const ExponentSet& exponents, const double* t,
                                const MultiIndex& alpha, double* out);

// e(t(x_n))ᵀ for every row x_n of `points` (original units): the n × size() monomial matrix.
Eigen::MatrixXd MonomialMatrix(const ExponentSet& exponents, const AxisScaling& scaling,
                               const Eigen::MatrixXd& points);

// The matrix T with e(t(x)) = T · e(x) for t = scaling.ToUnit(x): row i expands the scaled
// monomial e_i(t) into original monomials, by the binomial theorem. A downward-closed set maps
// into itself, so T is square and lower triangular. A polynomial with scaled coefficients a has
// original coefficients Tᵀ·a. For display and cross-checks only: in original units the
// coefficients of a high-degree polynomial can be badly conditioned.
Eigen::MatrixXd ScaledToOriginalMonomials(const ExponentSet& exponents, const AxisScaling& scaling);

}  // namespace orthocal
