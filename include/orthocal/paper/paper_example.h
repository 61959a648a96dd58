#pragma once
// The reproduction of the paper's worked example (the "coordinate-brightness raster sensor",
// docs/paper-reproduction.md): the exact basis quantities, the noise experiment for one seed and
// as a Monte Carlo over many, and the Ceres cross-check.
//
// Errors of the forward fit compare its monomial coefficients, in the paper's unscaled units,
// with the exact coefficients of (18). Residual errors after correction evaluate the inverse
// polynomial (20) at the regular parts y(x(n)) of the 75 lattice points and compare with x(n).

#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace orthocal::paper {

// One experimental condition.
struct Scenario {
  std::string key;          // for JSON, e.g. "paper"
  std::string description;  // for the table
  double sigma = 0.04;      // noise standard deviation (the paper: σ² = 0.0016)
  double q = 1.0;           // prior weight; the prior itself is zero, r = 1
};

// The four conditions orthocal paper reports: the paper's, noise off, q = 0, and noise off with
// q = 0, plus the reading σ = 0.0016 (the printed variance taken as a standard deviation).
std::vector<Scenario> StandardScenarios();

struct TrialErrors {
  double coefficient_max = 0.0;              // max |â − a| over 18 × 3 monomial coefficients
  double orthonormal_coefficient_max = 0.0;  // max |ĉ − c| in the orthonormal basis (4)
  double coordinate_max = 0.0;               // max |x̂1,2 − x1,2| after correction with (20)
  double coordinate_rms = 0.0;
  double brightness_max = 0.0;  // max |x̂3 − x3|
  double brightness_rms = 0.0;
  double inverse_gamma_16_1 = 0.0;  // γ̄16,1 of the basis built on the estimated ŷ(n)
};

// One noise realisation (or none when sigma = 0), drawn from `seed`.
TrialErrors RunTrial(const Scenario& scenario, std::uint64_t seed);

struct Statistic {
  double mean = 0.0, stddev = 0.0, median = 0.0, p05 = 0.0, p95 = 0.0, max = 0.0;
  // Fraction of trials at or below the paper's printed bound (when the metric has one).
  double fraction_within_paper = 0.0;
};

struct MonteCarlo {
  Scenario scenario;
  int trials = 0;
  Statistic coefficient_max, orthonormal_coefficient_max, coordinate_max, coordinate_rms,
      brightness_max, brightness_rms, inverse_gamma_16_1;
};

// Trials with seeds first_seed, first_seed + 1, …
MonteCarlo RunMonteCarlo(const Scenario& scenario, int trials, std::uint64_t first_seed);

// A polynomial in one variable, c[0] + c[1]·x + …, as a readable string with 3 decimals.
std::string FormatPolynomial1D(const Eigen::VectorXd& coefficients, const std::string& variable);

struct Reproduction {
  // v⁽ʲ⁾_i in the paper's unscaled variables: v[j].row(i) = coefficients of 1, x, x², …
  std::vector<Eigen::MatrixXd> v;
  // The row γ16,· of the tensor basis (17), unscaled, and of the inverse basis built on the
  // noise-free regular parts y(n) and on one seed's estimates ŷ(n) = P̂(x(n)) (paper scenario).
  Eigen::RowVectorXd gamma_16;
  Eigen::RowVectorXd inverse_gamma_16_true_y;
  Eigen::RowVectorXd inverse_gamma_16_estimated_y;
  // max |y(x(n)) − x(n)| over the lattice: coordinates and brightness.
  double original_coordinate_max = 0.0;
  double original_brightness_max = 0.0;
  // Single seed and Monte Carlo, for every standard scenario.
  std::uint64_t seed = 1;
  std::vector<TrialErrors> single;
  std::vector<MonteCarlo> monte_carlo;
  // Ceres on the paper scenario's data for `seed`: max |a_orthonormal − a_ceres| over the scaled
  // monomial coefficients, at q = 0 and with the q = 1 prior; and the largest coefficient.
  double ceres_difference_q0 = 0.0;
  double ceres_difference_q1 = 0.0;
  double coefficient_scale = 0.0;
  bool ceres_converged = false;
};

// Everything `orthocal paper` prints. seeds ≥ 1 Monte Carlo trials from seed `seed` on.
Reproduction Reproduce(int seeds, std::uint64_t seed);

// The paper's printed values.
struct PaperValues {
  static constexpr double kV1 = 1.414, kV2Constant = -1.195, kV2Square = 2.390;
  static constexpr double kV3Constant = -1.225, kV3Linear = 2.450;
  static constexpr double kGamma16_1 = 2.070, kInverseGamma16_1 = 2.009;
  static constexpr double kCoefficientError = 0.014, kCoordinateResidual = 0.025,
                          kBrightnessResidual = 0.016;
  static constexpr double kOriginalCoordinate = 0.496, kOriginalBrightness = 0.360;
};

}  // namespace orthocal::paper
