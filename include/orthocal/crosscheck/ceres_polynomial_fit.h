#pragma once
// The cross-check: the same monomial model as an orthonormal fit, solved by Ceres.
//
// The unknowns are the scaled monomial coefficients a (one block per output component), each
// observation is one residual block z_n − e(t_n)ᵀa (optionally under a robust loss), and the
// prior of (12)–(14) is one more block, √q·(G·a − ĉ(0)) with G = Γ^{-T} (so c = G·a). With the same
// q, the problem Ceres solves is exactly the one (14) solves in closed form. Ceres runs with the
// dense QR linear solver and tolerances tight enough that the answer agrees to rounding.
//
// This header includes no Ceres; only ceres_polynomial_fit.cc does.

#include <string>

#include <Eigen/Core>

#include "orthocal/core/orthonormal_basis.h"

namespace orthocal {

enum class RobustLoss { kNone, kHuber, kCauchy };

struct CeresFitOptions {
  double q = 0.0;
  // ĉ(0) in the orthonormal basis, terms × components; empty means zero.
  Eigen::MatrixXd prior;
  RobustLoss loss = RobustLoss::kNone;
  // The loss's scale, in the units of z: residuals beyond it are down-weighted.
  double loss_scale = 1.0;
  int max_iterations = 100;
};

struct CeresFitResult {
  // Scaled monomial coefficients, terms × components, as PolynomialMap stores them.
  Eigen::MatrixXd coefficients;
  int iterations = 0;
  bool converged = false;
  std::string report;  // Ceres's brief report of the last component
};

// Fits every column of z (n × p) over x (n × k) with the exponents and scaling of `basis`.
// Throws InputError for mismatched sizes or non-finite input.
CeresFitResult FitWithCeres(const OrthonormalBasis& basis, const Eigen::MatrixXd& x,
                            const Eigen::MatrixXd& z, const CeresFitOptions& options = {});

// The name of a loss, for tables: "none", "huber", "cauchy".
std::string RobustLossName(RobustLoss loss);

}  // namespace orthocal
