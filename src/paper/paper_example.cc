#include "orthocal/paper/paper_example.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "orthocal/core/lattice.h"
#include "orthocal/core/monomials.h"
#include "orthocal/core/polynomial_fit.h"
#include "orthocal/crosscheck/ceres_polynomial_fit.h"
#include "orthocal/sim/gaussian_noise.h"
#include "orthocal/sim/paper_sensor.h"

namespace orthocal::paper {
namespace {

constexpr int kTerm16 = 16;  // (i'1, i'2, i'3) = (1, 2, 1)

Eigen::MatrixXd NoisyMeasurements(const Eigen::MatrixXd& y, double sigma, std::uint64_t seed) {
  Eigen::MatrixXd z = y;
  if (sigma == 0.0) return z;
  sim::GaussianNoise noise(seed);
  for (Eigen::Index n = 0; n < z.rows(); ++n) {
    for (Eigen::Index k = 0; k < z.cols(); ++k) z(n, k) += noise.Normal(0.0, sigma);
  }
  return z;
}

FitOptions Options(double q) {
  FitOptions options;
  options.q = q;
  options.input_names = {"x1", "x2", "x3"};
  options.output_names = {"y1", "y2", "y3"};
  return options;
}

// γ rows of a basis in the unscaled monomials.
Eigen::MatrixXd UnscaledGamma(const OrthonormalBasis& basis) {
  return basis.gamma() * ScaledToOriginalMonomials(basis.exponents(), basis.scaling());
}

Statistic Summarise(std::vector<double> values, double bound) {
  Statistic s;
  const double n = static_cast<double>(values.size());
  for (double v : values) s.mean += v / n;
  for (double v : values) s.stddev += (v - s.mean) * (v - s.mean);
  s.stddev = values.size() > 1 ? std::sqrt(s.stddev / (n - 1.0)) : 0.0;
  std::sort(values.begin(), values.end());
  auto quantile = [&](double p) {
    const double pos = p * (n - 1.0);
    const size_t lo = static_cast<size_t>(std::floor(pos));
    const size_t hi = std::min(values.size() - 1, lo + 1);
    return values[lo] + (pos - static_cast<double>(lo)) * (values[hi] - values[lo]);
  };
  s.median = quantile(0.5);
  s.p05 = quantile(0.05);
  s.p95 = quantile(0.95);
  s.max = values.back();
  if (bound > 0.0) {
    s.fraction_within_paper =
        static_cast<double>(std::upper_bound(values.begin(), values.end(), bound) -
                            values.begin()) /
        n;
  }
  return s;
}

}  // namespace

std::vector<Scenario> StandardScenarios() {
  return {
      {"paper", "paper: sigma^2 = 0.0016, q = 1", 0.04, 1.0},
      {"noise_off", "noise off, q = 1", 0.0, 1.0},
      {"q0", "sigma^2 = 0.0016, q = 0", 0.04, 0.0},
      {"noise_off_q0", "noise off, q = 0", 0.0, 0.0},
      {"sigma_0016", "sigma = 0.0016 (variance read as sd), q = 1", 0.0016, 1.0},
  };
}

TrialErrors RunTrial(const Scenario& scenario, std::uint64_t seed) {
  const Eigen::MatrixXd x = sim::PaperLattice();
  const Eigen::MatrixXd y = sim::PaperSensorRegularParts(x);
  const Eigen::MatrixXd z = NoisyMeasurements(y, scenario.sigma, seed);
  const ExponentSet exponents = sim::PaperExponents();

  // Forward: (13)/(14) in the tensor basis (17).
  const PolynomialFit forward = PolynomialFit::Fit(exponents, x, z, Options(scenario.q));
  TrialErrors e;
  e.coefficient_max =
      (forward.map().OriginalCoefficients() - sim::PaperTrueCoefficients()).cwiseAbs().maxCoeff();
  // The exact orthonormal coefficients: (1/N) Σ u(x_n) y(x_n)ᵀ, since y lies in the span.
  const Eigen::MatrixXd u = forward.basis().EvaluateRows(x);
  const Eigen::MatrixXd c_true = u.transpose() * y / static_cast<double>(x.rows());
  e.orthonormal_coefficient_max =
      (forward.orthonormal_coefficients() - c_true).cwiseAbs().maxCoeff();

  // Inverse: (15)/(16) in the basis (7) built on ŷ(n) = P̂(x(n)).
  FitOptions inverse_options;  // names follow from the forward fit
  inverse_options.q = scenario.q;
  const PolynomialFit inverse = FitInverse(forward, x, exponents, inverse_options);
  const Eigen::MatrixXd residual = inverse.Predict(y) - x;
  e.coordinate_max = residual.leftCols(2).cwiseAbs().maxCoeff();
  e.coordinate_rms = std::sqrt(residual.leftCols(2).squaredNorm() / (2.0 * x.rows()));
  e.brightness_max = residual.col(2).cwiseAbs().maxCoeff();
  e.brightness_rms = std::sqrt(residual.col(2).squaredNorm() / static_cast<double>(x.rows()));
  e.inverse_gamma_16_1 = UnscaledGamma(inverse.basis())(kTerm16, 1);
  return e;
}

MonteCarlo RunMonteCarlo(const Scenario& scenario, int trials, std::uint64_t first_seed) {
  MonteCarlo mc;
  mc.scenario = scenario;
  // Without noise every trial is the same: one is enough.
  mc.trials = scenario.sigma == 0.0 ? 1 : std::max(1, trials);
  std::vector<double> coef, ortho, cmax, crms, bmax, brms, gamma;
  for (int t = 0; t < mc.trials; ++t) {
    const TrialErrors e = RunTrial(scenario, first_seed + static_cast<std::uint64_t>(t));
    coef.push_back(e.coefficient_max);
    ortho.push_back(e.orthonormal_coefficient_max);
    cmax.push_back(e.coordinate_max);
    crms.push_back(e.coordinate_rms);
    bmax.push_back(e.brightness_max);
    brms.push_back(e.brightness_rms);
    gamma.push_back(e.inverse_gamma_16_1);
  }
  mc.coefficient_max = Summarise(coef, PaperValues::kCoefficientError);
  mc.orthonormal_coefficient_max = Summarise(ortho, PaperValues::kCoefficientError);
  mc.coordinate_max = Summarise(cmax, PaperValues::kCoordinateResidual);
  mc.coordinate_rms = Summarise(crms, PaperValues::kCoordinateResidual);
  mc.brightness_max = Summarise(bmax, PaperValues::kBrightnessResidual);
  mc.brightness_rms = Summarise(brms, PaperValues::kBrightnessResidual);
  mc.inverse_gamma_16_1 = Summarise(gamma, 0.0);
  return mc;
}

std::string FormatPolynomial1D(const Eigen::VectorXd& c, const std::string& variable) {
  std::string out;
  for (Eigen::Index i = 0; i < c.size(); ++i) {
    if (std::abs(c[i]) < 5e-4) continue;
    char buffer[64];
    const double magnitude = std::abs(c[i]);
    const char* sign = c[i] < 0 ? "-" : "+";
    if (out.empty()) {
      std::snprintf(buffer, sizeof(buffer), "%s%.3f", c[i] < 0 ? "-" : "", magnitude);
    } else {
      std::snprintf(buffer, sizeof(buffer), " %s %.3f", sign, magnitude);
    }
    out += buffer;
    if (i >= 1) out += "*" + variable;
    if (i >= 2) out += "^" + std::to_string(i);
  }
  return out.empty() ? "0" : out;
}

Reproduction Reproduce(int seeds, std::uint64_t seed) {
  Reproduction r;
  r.seed = seed;
  const Eigen::MatrixXd x = sim::PaperLattice();
  const Eigen::MatrixXd y = sim::PaperSensorRegularParts(x);
  const ExponentSet exponents = sim::PaperExponents();

  // The tensor basis (17) on the lattice, and its 1-D factors in unscaled variables.
  const LatticeStructure lattice = AnalyzeLattice(x);
  const AxisScaling scaling = AxisScaling::FromPoints(x);
  const OrthonormalBasis basis = OrthonormalBasis::Tensor(exponents, lattice.axis_values, scaling);
  for (int j = 0; j < 3; ++j) {
    const ExponentSet one_axis = ExponentSet::Tensor({exponents.max_degrees()[j]});
    AxisScaling axis_scaling =
        AxisScaling::FromCenterAndHalfRange(Eigen::VectorXd::Constant(1, scaling.center()[j]),
                                            Eigen::VectorXd::Constant(1, scaling.half_range()[j]));
    r.v.push_back(basis.factors()[j].monomial_coefficients() *
                  ScaledToOriginalMonomials(one_axis, axis_scaling));
  }
  r.gamma_16 = UnscaledGamma(basis).row(kTerm16);

  // The inverse basis (7) on the noise-free regular parts.
  const OrthonormalBasis inverse_true =
      OrthonormalBasis::OnPoints(exponents, y, Eigen::VectorXd(), AxisScaling::FromPoints(y));
  r.inverse_gamma_16_true_y = UnscaledGamma(inverse_true).row(kTerm16);

  const Eigen::MatrixXd distortion = y - x;
  r.original_coordinate_max = distortion.leftCols(2).cwiseAbs().maxCoeff();
  r.original_brightness_max = distortion.col(2).cwiseAbs().maxCoeff();

  const std::vector<Scenario> scenarios = StandardScenarios();
  for (const Scenario& s : scenarios) {
    r.single.push_back(RunTrial(s, seed));
    r.monte_carlo.push_back(RunMonteCarlo(s, seeds, seed));
  }

  // One seed of the paper scenario: the inverse basis on ŷ(n), and the Ceres cross-check.
  const Scenario& paper = scenarios.front();
  const Eigen::MatrixXd z = NoisyMeasurements(y, paper.sigma, seed);
  const PolynomialFit forward_q1 = PolynomialFit::Fit(exponents, x, z, Options(1.0));
  FitOptions inverse_options;
  inverse_options.q = 1.0;
  const PolynomialFit inverse_q1 = FitInverse(forward_q1, x, exponents, inverse_options);
  r.inverse_gamma_16_estimated_y = UnscaledGamma(inverse_q1.basis()).row(kTerm16);

  const PolynomialFit forward_q0 = PolynomialFit::Fit(exponents, x, z, Options(0.0));
  CeresFitOptions ceres_q0;
  const CeresFitResult ceres0 = FitWithCeres(forward_q0.basis(), x, z, ceres_q0);
  CeresFitOptions ceres_q1;
  ceres_q1.q = 1.0;  // zero prior, as in the estimator
  const CeresFitResult ceres1 = FitWithCeres(forward_q1.basis(), x, z, ceres_q1);
  r.ceres_difference_q0 =
      (forward_q0.map().coefficients() - ceres0.coefficients).cwiseAbs().maxCoeff();
  r.ceres_difference_q1 =
      (forward_q1.map().coefficients() - ceres1.coefficients).cwiseAbs().maxCoeff();
  r.coefficient_scale = forward_q0.map().coefficients().cwiseAbs().maxCoeff();
  r.ceres_converged = ceres0.converged && ceres1.converged;
  return r;
}

}  // namespace orthocal::paper
