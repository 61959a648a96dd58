#pragma once
// The paper's coordinate-brightness raster sensor, (18), and its calibration lattice.
//
//   y1(x) = (x1 + 0.36·x1·x2²)(1 + 0.1·x3)
//   y2(x) = (x2 + 0.36·x1²·x2)(1 + 0.1·x3)
//   y3(x) = x3·[1 − 0.18·(x1² + x2²)]
//
// The optical field (x1, x2) is the square [-1, 1]², brightness x3 lies in [0, 1]. The lattice
// has step 0.5 in x1 and x2 and three illumination levels x3 ∈ {0, 0.5, 1}: N = 5·5·3 = 75.

#include <Eigen/Core>

#include "orthocal/core/exponent_set.h"

namespace orthocal::sim {

// y(x), the regular part of the measurement.
Eigen::Vector3d PaperSensorRegularPart(const Eigen::Vector3d& x);
// y at every row of x.
Eigen::MatrixXd PaperSensorRegularParts(const Eigen::MatrixXd& x);

// The 75 lattice points, one per row, x1 varying fastest, then x2, then x3.
Eigen::MatrixXd PaperLattice();

// The degrees of (19): s1 = s2 = 2, s3 = 1, 18 terms.
ExponentSet PaperExponents();

// The exact coefficients of (18) in the unscaled monomials x1^i1 x2^i2 x3^i3 of PaperExponents(),
// one column per component: (18) is itself a polynomial of that set.
Eigen::MatrixXd PaperTrueCoefficients();

}  // namespace orthocal::sim
