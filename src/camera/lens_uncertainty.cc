#include "lens_uncertainty.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>
#include <vector>

#include <Eigen/Cholesky>

#include "alternation.h"
#include "orthocal/core/parallel_for.h"
#include "orthocal/core/robust_statistics.h"

namespace orthocal::camera {

// The projection uncertainty at a converged fit (with values), for noise σ per component: with
// the parameters' covariance σ² S⁻¹ (S the reduced normal matrix), P's coefficients have
//   Cov(c_k, c_l) = σ² n / (q + n)² (I − Π_k) δ_kl + M_k σ² S⁻¹ M_lᵀ,
// the first term P's own noise at fixed poses, the second what the poses' noise moves it by (the
// two are uncorrelated: the reduced gradient is orthogonal to P's fit).
std::optional<ProjectionUncertainty> UncertaintyOf(const std::vector<BoardView>& views,
                                                   const LensFit& fit, const Gauge& gauge, double q,
                                                   double sigma) {
  const CoupledSystem system = BuildCoupledSystem(views, fit, gauge, q);
  const Eigen::LDLT<Eigen::MatrixXd> ldlt(system.s);
  if (ldlt.info() != Eigen::Success || !(ldlt.rcond() > 1e-14)) return std::nullopt;
  const Eigen::MatrixXd s_inverse = ldlt.solve(Eigen::MatrixXd::Identity(system.p, system.p));
  const int m = static_cast<int>(fit.fit.values.cols());
  const double n = static_cast<double>(fit.rows.size()), d = q + n;
  ProjectionUncertainty out;
  out.basis = fit.fit.basis;
  out.sigma = sigma;
  out.covariance = Eigen::MatrixXd::Zero(2 * m, 2 * m);
  const double s2 = sigma * sigma;
  for (int k = 0; k < 2; ++k) {
    const Eigen::MatrixXd& a = fit.fit.constraint_rows[static_cast<size_t>(k)];
    Eigen::MatrixXd free = Eigen::MatrixXd::Identity(m, m);  // I − Π_k
    if (a.rows() > 0) free -= a.transpose() * (a * a.transpose()).ldlt().solve(a);
    out.covariance.block(k * m, k * m, m, m) += s2 * n / (d * d) * free;
    for (int l = 0; l < 2; ++l) {
      out.covariance.block(k * m, l * m, m, m) += s2 * system.m[static_cast<size_t>(k)] *
                                                  s_inverse *
                                                  system.m[static_cast<size_t>(l)].transpose();
    }
  }
  return out;
}

// The uncertainty over the frame (a grid 16 px apart, for the report) and its summary figures.
void SummariseUncertainty(const ProjectionUncertainty& u, model::CameraModel* m,
                          UncertaintyGrid* grid) {
  const double level = m->DefaultLevel();
  grid->step = 16;
  grid->cols = (m->width + grid->step - 1) / grid->step;
  grid->rows = (m->height + grid->step - 1) / grid->step;
  grid->sigma.assign(static_cast<size_t>(grid->cols * grid->rows),
                     std::numeric_limits<double>::quiet_NaN());
  ParallelFor(grid->rows, [&](int r) {
    for (int c = 0; c < grid->cols; ++c) {
      const auto s = u.SigmaAt(*m, grid->Pixel(c, r), level);
      if (s) grid->sigma[static_cast<size_t>(r * grid->cols + c)] = *s;
    }
  });
  const model::CoverageIndex coverage = model::CoverageIndex::OfViews(m->views);
  std::vector<double> covered;
  for (int r = 0; r < grid->rows; ++r) {
    for (int c = 0; c < grid->cols; ++c) {
      const double s = grid->At(c, r);
      if (std::isfinite(s) && coverage.Inside(grid->Pixel(c, r))) covered.push_back(s);
    }
  }
  model::CameraSummary& s = m->summary;
  s.uncertainty_center =
      u.SigmaAt(*m, Eigen::Vector2d(0.5 * (m->width - 1), 0.5 * (m->height - 1)), level);
  const double w = m->width - 1.0, h = m->height - 1.0, e = 24.0;
  std::optional<double> worst;
  for (const Eigen::Vector2d& p : {Eigen::Vector2d(e, e), Eigen::Vector2d(w - e, e),
                                   Eigen::Vector2d(e, h - e), Eigen::Vector2d(w - e, h - e)}) {
    const auto v = u.SigmaAt(*m, p, level);
    if (v) worst = std::max(worst.value_or(0.0), *v);
  }
  s.uncertainty_corners = worst;
  if (!covered.empty()) {
    s.uncertainty_covered_median = UpperMedian(covered);
    s.uncertainty_covered_max = *std::max_element(covered.begin(), covered.end());
  }
}

Eigen::Matrix2d ProjectionUncertainty::AtU(const Eigen::Vector2d& u, double level) const {
  const Eigen::VectorXd phi = basis.Evaluate(Eigen::Vector3d(u.x(), u.y(), level));
  const Eigen::Index m = phi.size();
  Eigen::Matrix2d c;
  for (int k = 0; k < 2; ++k) {
    for (int l = 0; l < 2; ++l) c(k, l) = phi.dot(covariance.block(k * m, l * m, m, m) * phi);
  }
  return c;
}

std::optional<double> ProjectionUncertainty::SigmaAt(const model::CameraModel& model,
                                                     const Eigen::Vector2d& pixel,
                                                     double level) const {
  const auto u = model.UnprojectToU(pixel, level);
  if (!u) return std::nullopt;
  return std::sqrt(0.5 * AtU(*u, level).trace());
}

}  // namespace orthocal::camera
