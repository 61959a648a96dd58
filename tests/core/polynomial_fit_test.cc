#include "orthocal/core/polynomial_fit.h"

#include <cmath>

#include <Eigen/Cholesky>
#include <Eigen/QR>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "orthocal/core/monomials.h"
#include "orthocal/sim/gaussian_noise.h"
#include "test_support.h"

namespace orthocal {
namespace {

using ::orthocal::testing::CartesianLattice;
using ::orthocal::testing::ErrorOf;
using ::testing::HasSubstr;

// A smooth camera-like map: board (x, y) and level → pixel (u, v) and intensity.
Eigen::MatrixXd CameraLike(const Eigen::MatrixXd& x) {
  Eigen::MatrixXd z(x.rows(), 3);
  for (Eigen::Index n = 0; n < x.rows(); ++n) {
    const double bx = x(n, 0), by = x(n, 1), level = x(n, 2);
    const double r2 = bx * bx + by * by;
    const double w = 1.0 + 0.05 * bx - 0.03 * by;  // perspective
    z(n, 0) = 320.0 + 900.0 * bx * (1.0 - 0.8 * r2) / w;
    z(n, 1) = 240.0 + 900.0 * by * (1.0 - 0.8 * r2) / w;
    z(n, 2) = 200.0 * std::pow(level, 0.8) * (1.0 - 1.5 * r2);
  }
  return z;
}

// The same, exactly a polynomial of degrees (3, 3, 1): fits of that degree have no model error.
Eigen::MatrixXd PolynomialCamera(const Eigen::MatrixXd& x) {
  Eigen::MatrixXd z(x.rows(), 3);
  for (Eigen::Index n = 0; n < x.rows(); ++n) {
    const double bx = x(n, 0), by = x(n, 1), level = x(n, 2);
    const double r2 = bx * bx + by * by;
    z(n, 0) = 320.0 + 900.0 * bx * (1.0 - 0.8 * r2) + 40.0 * bx * by;
    z(n, 1) = 240.0 + 900.0 * by * (1.0 - 0.8 * r2) - 25.0 * by * by;
    z(n, 2) = 200.0 * level * (1.0 - 1.5 * r2);
  }
  return z;
}

Eigen::MatrixXd Lattice(int nx, int ny, std::vector<double> levels) {
  std::vector<double> xs(nx), ys(ny);
  for (int i = 0; i < nx; ++i) xs[i] = -0.2 + 0.4 * i / (nx - 1);
  for (int i = 0; i < ny; ++i) ys[i] = -0.15 + 0.3 * i / (ny - 1);
  return CartesianLattice({xs, ys, levels});
}

Eigen::MatrixXd AddNoise(Eigen::MatrixXd z, double sigma, std::uint64_t seed) {
  sim::GaussianNoise noise(seed);
  for (Eigen::Index i = 0; i < z.size(); ++i) z.data()[i] += sigma * noise.Normal();
  return z;
}

Eigen::MatrixXd DropRow(const Eigen::MatrixXd& m, Eigen::Index row) {
  Eigen::MatrixXd out(m.rows() - 1, m.cols());
  out << m.topRows(row), m.bottomRows(m.rows() - row - 1);
  return out;
}

TEST(PolynomialFit, CompleteLatticeTakesTheTensorPath) {
  const Eigen::MatrixXd x = Lattice(6, 5, {0.25, 0.5, 1.0});
  const PolynomialFit fit = PolynomialFit::Fit(ExponentSet::Tensor({3, 3, 2}), x, CameraLike(x));
  EXPECT_TRUE(fit.basis().is_tensor());
  EXPECT_EQ(fit.cycles(), 1);
  EXPECT_EQ(fit.nodes(), 90);
  // Two cycles are still a complete lattice; one extra repeat is not.
  Eigen::MatrixXd twice(180, 3);
  twice << x, x;
  EXPECT_EQ(PolynomialFit::Fit(ExponentSet::Tensor({3, 3, 2}), twice, CameraLike(twice)).cycles(),
            2);
  Eigen::MatrixXd extra(91, 3);
  extra << x, x.row(7);
  const PolynomialFit general =
      PolynomialFit::Fit(ExponentSet::Tensor({3, 3, 2}), extra, CameraLike(extra));
  EXPECT_FALSE(general.basis().is_tensor());
}

TEST(PolynomialFit, LeaveOneOutEqualsBruteForceRefits) {
  const Eigen::MatrixXd x = Lattice(5, 4, {0.25, 0.5, 1.0});
  const Eigen::MatrixXd z = AddNoise(CameraLike(x), 0.5, 41);
  const ExponentSet e = ExponentSet::Tensor({2, 2, 1});
  for (double q : {0.0, 3.0}) {
    FitOptions options;
    options.q = q;
    const PolynomialFit fit = PolynomialFit::Fit(e, x, z, options);
    const Eigen::MatrixXd u = fit.basis().EvaluateRows(x);
    for (Eigen::Index n = 0; n < x.rows(); ++n) {
      Eigen::RowVectorXd predicted;
      if (q == 0.0) {
        // A true refit: the lattice now misses a corner, so this takes the general path.
        const PolynomialFit refit = PolynomialFit::Fit(e, DropRow(x, n), DropRow(z, n), options);
        ASSERT_FALSE(refit.basis().is_tensor());
        predicted = refit.Predict(x.row(n));
      } else {
        // The same ridge problem (same basis, same q) without observation n, solved directly.
        const Eigen::MatrixXd un = DropRow(u, n), zn = DropRow(z, n);
        const Eigen::MatrixXd lhs =
            un.transpose() * un + q * Eigen::MatrixXd::Identity(u.cols(), u.cols());
        const Eigen::MatrixXd c = lhs.ldlt().solve(un.transpose() * zn);
        predicted = u.row(n) * c;
      }
      const Eigen::RowVectorXd brute = z.row(n) - predicted;
      EXPECT_LT((brute - fit.loo_residuals().row(n)).cwiseAbs().maxCoeff(), 1e-9)
          << "q " << q << " observation " << n;
    }
  }
}

TEST(PolynomialFit, IncompleteLatticeIsExactLeastSquares) {
  const Eigen::MatrixXd full = Lattice(7, 6, {0.2, 0.6, 1.0});
  // Drop every fifth observation: the lattice misses corners all over.
  std::vector<Eigen::Index> keep;
  for (Eigen::Index n = 0; n < full.rows(); ++n) {
    if (n % 5 != 2) keep.push_back(n);
  }
  Eigen::MatrixXd x(keep.size(), 3);
  for (size_t i = 0; i < keep.size(); ++i) x.row(i) = full.row(keep[i]);
  const Eigen::MatrixXd z = AddNoise(CameraLike(x), 0.2, 42);
  const ExponentSet e = ExponentSet::TotalDegree({4, 4, 2}, 5);
  const PolynomialFit fit = PolynomialFit::Fit(e, x, z);
  ASSERT_FALSE(fit.basis().is_tensor());
  // M = (q + n) I on the observed points: the basis is orthonormal on them.
  const Eigen::MatrixXd u = fit.basis().EvaluateRows(x);
  const Eigen::MatrixXd m = u.transpose() * u / static_cast<double>(x.rows());
  EXPECT_LT((m - Eigen::MatrixXd::Identity(e.size(), e.size())).cwiseAbs().maxCoeff(), 1e-12);
  // Independent truth: column-pivoting QR on the scaled monomials.
  const Eigen::MatrixXd mono = MonomialMatrix(e, fit.map().scaling(), x);
  const Eigen::MatrixXd a = mono.colPivHouseholderQr().solve(z);
  EXPECT_LT((fit.map().coefficients() - a).cwiseAbs().maxCoeff(), 1e-8 * a.cwiseAbs().maxCoeff());
}

TEST(PolynomialFit, NoiseEstimateAndPredictionSpreadMatchMonteCarlo) {
  const Eigen::MatrixXd x = Lattice(8, 7, {0.25, 0.5, 0.75, 1.0});
  const Eigen::MatrixXd y = PolynomialCamera(x);
  const ExponentSet e = ExponentSet::Tensor({3, 3, 2});
  const double sigma = 0.4;
  const Eigen::Vector3d probe(0.05, -0.07, 0.6);  // off the lattice
  const int trials = 400;
  std::vector<double> predictions, sigmas;
  double reported = 0.0;  // the prediction sd the first fit reports, rescaled to the true σ
  for (int t = 0; t < trials; ++t) {
    const Eigen::MatrixXd z = AddNoise(y, sigma, 1000 + t);
    // The spread with a prior (q = 2 shrinks, and the formula carries q) ...
    FitOptions options;
    options.q = 2.0;
    const PolynomialFit fit = PolynomialFit::Fit(e, x, z, options);
    predictions.push_back(fit.map().Evaluate(probe)[0]);
    if (t == 0) {
      reported = fit.PredictionStddev(probe)[0] / *fit.diagnostics()[0].noise_sigma * sigma;
    }
    // ... and σ̂ without one, since the prior's shrinkage is a bias that σ̂ would absorb.
    sigmas.push_back(*PolynomialFit::Fit(e, x, z).diagnostics()[0].noise_sigma);
  }
  double mean = 0.0, mean_sigma = 0.0;
  for (int t = 0; t < trials; ++t) {
    mean += predictions[t] / trials;
    mean_sigma += sigmas[t] / trials;
  }
  double var = 0.0;
  for (double p : predictions) var += (p - mean) * (p - mean) / (trials - 1);
  // sd of a sample sd from 400 trials is ≈ 3.5 %; allow 4 of those.
  EXPECT_NEAR(std::sqrt(var), reported, 0.14 * reported);
  // σ̂ is nearly unbiased once the ridge's trace is removed (224 points, 48 terms).
  EXPECT_NEAR(mean_sigma, sigma, 0.02 * sigma);
}

TEST(PolynomialFit, InverseUndoesTheForwardMap) {
  const Eigen::MatrixXd x = Lattice(9, 8, {0.25, 0.5, 0.75, 1.0});
  const Eigen::MatrixXd z = CameraLike(x);
  const PolynomialFit forward = PolynomialFit::Fit(ExponentSet::Tensor({5, 5, 3}), x, z);
  double previous = 1e300;
  for (int degree : {2, 4, 6}) {
    const PolynomialFit inverse =
        FitInverse(forward, x, ExponentSet::TotalDegree({degree, degree, 3}, degree + 1));
    EXPECT_EQ(inverse.map().input_names().size(), 3u);
    const Eigen::MatrixXd round_trip = inverse.Predict(forward.Predict(x)) - x;
    const double board_error = round_trip.leftCols(2).cwiseAbs().maxCoeff();
    EXPECT_LT(board_error, previous) << "degree " << degree;  // higher degree, smaller error
    previous = board_error;
  }
  // At degree 6 the round trip is far below a micron of a 0.4 m board.
  EXPECT_LT(previous, 1e-4);
}

TEST(PolynomialFit, RejectionsNameTheProblem) {
  const Eigen::MatrixXd x = Lattice(4, 4, {0.25, 0.5, 1.0});
  Eigen::MatrixXd z = CameraLike(x);
  FitOptions named;
  named.input_names = {"board_x", "board_y", "level"};
  named.output_names = {"pixel_x", "pixel_y", "intensity"};
  EXPECT_THAT(
      ErrorOf([&] {
        PolynomialFit::Fit(ExponentSet::Tensor({2, 2, 3}), x, z, named);
      }),
      HasSubstr("degree 3 along axis level needs at least 4 distinct values, the lattice has 3"));
  Eigen::MatrixXd bad = z;
  bad(3, 1) = std::nan("");
  EXPECT_THAT(ErrorOf([&] {
                PolynomialFit::Fit(ExponentSet::Tensor({1, 1, 1}), x, bad, named);
              }),
              HasSubstr("measurement 3 has a non-finite pixel_y"));
  Eigen::MatrixXd bad_x = x;
  bad_x(5, 2) = std::numeric_limits<double>::infinity();
  EXPECT_THAT(ErrorOf([&] {
                PolynomialFit::Fit(ExponentSet::Tensor({1, 1, 1}), bad_x, z, named);
              }),
              HasSubstr("point 5 has a non-finite level"));
  EXPECT_THAT(ErrorOf([&] {
                PolynomialFit::Fit(ExponentSet::Tensor({3, 3, 2}), x.topRows(40), z.topRows(40));
              }),
              HasSubstr("48 polynomial terms need at least 48 points, got 40"));
  EXPECT_THAT(ErrorOf([&] {
                PolynomialFit::Fit(ExponentSet::Tensor({1, 1}), x, z);
              }),
              HasSubstr("the points have 3 coordinates, the exponent set has 2 axes"));
  EXPECT_THAT(ErrorOf([&] {
                PolynomialFit::Fit(ExponentSet::Tensor({1, 1, 1}), x, z.topRows(5));
              }),
              HasSubstr("48 points but 5 measurements"));
  FitOptions tensor = named;
  tensor.path = BasisPath::kTensor;
  EXPECT_THAT(
      ErrorOf([&] {
        PolynomialFit::Fit(ExponentSet::Tensor({1, 1, 1}), DropRow(x, 0), DropRow(z, 0), tensor);
      }),
      HasSubstr("the tensor basis needs a complete lattice"));
  const PolynomialFit forward = PolynomialFit::Fit(ExponentSet::Tensor({1, 1, 1}), x, z);
  EXPECT_THAT(ErrorOf([&] {
                FitInverse(forward, x, ExponentSet::Tensor({1, 1}));
              }),
              HasSubstr("the exponent set has 2 axes, the forward map 3 outputs"));
}

}  // namespace
}  // namespace orthocal
