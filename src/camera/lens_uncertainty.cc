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

namespace {

// ∂pixel/∂ω for the ray whose core point is u, ω a small rotation of the camera frame (the ray
// moves by ω × p), dpdu = ∂pixel/∂u there.
Eigen::Matrix<double, 2, 3> RotationJacobian(model::CoreProjection core, const Eigen::Vector2d& u,
                                             const Eigen::Matrix2d& dpdu) {
  const Eigen::Vector3d p = model::CoreRay(core, u);
  Eigen::Matrix<double, 2, 3> du_dp;
  model::CoreFromPoint(core, p, &du_dp);
  Eigen::Matrix3d cross;
  cross << 0, -p.z(), p.y(), p.z(), 0, -p.x(), -p.y(), p.x(), 0;  // [p]×: ω × p = −[p]× ω
  return -dpdu * du_dp * cross;
}

// The 2 × 2m map from P's coefficients (in the fit's basis) to the pixel at φ.
Eigen::MatrixXd PixelRows(const Eigen::VectorXd& phi) {
  const Eigen::Index m = phi.size();
  Eigen::MatrixXd j = Eigen::MatrixXd::Zero(2, 2 * m);
  j.row(0).head(m) = phi.transpose();
  j.row(1).tail(m) = phi.transpose();
  return j;
}

// The least-squares rotation of the camera frame implied by a change of P over the covered frame
// (a grid `step` px apart): ω = (Σ Gᵢᵀ Gᵢ)⁻¹ Σ Gᵢᵀ Jᵢ δc. Empty when nothing is covered.
Eigen::MatrixXd RotationGain(const ProjectionUncertainty& u, const model::CameraModel& m,
                             const model::CoverageIndex& coverage, double step) {
  const double level = m.DefaultLevel();
  const Eigen::Index m2 = u.covariance.cols();
  std::vector<Eigen::Vector2d> pixels;
  for (const Eigen::Vector2d& p : FrameGrid(m.width, m.height, step)) {
    if (coverage.Inside(p)) pixels.push_back(p);
  }
  std::vector<Eigen::Matrix3d> a(pixels.size(), Eigen::Matrix3d::Zero());
  std::vector<Eigen::MatrixXd> b(pixels.size());
  ParallelFor(static_cast<int>(pixels.size()), [&](int i) {
    const auto uu = m.UnprojectToU(pixels[static_cast<size_t>(i)], level);
    if (!uu) return;
    Eigen::Matrix2d dpdu;
    m.Forward(*uu, level, &dpdu);
    const Eigen::Matrix<double, 2, 3> g = RotationJacobian(u.core, *uu, dpdu);
    a[static_cast<size_t>(i)] = g.transpose() * g;
    b[static_cast<size_t>(i)] =
        g.transpose() * PixelRows(u.basis.Evaluate(Eigen::Vector3d(uu->x(), uu->y(), level)));
  });
  Eigen::Matrix3d sa = Eigen::Matrix3d::Zero();
  Eigen::MatrixXd sb = Eigen::MatrixXd::Zero(3, m2);
  for (size_t i = 0; i < pixels.size(); ++i) {  // in order: the same sums with any threads
    if (b[i].size() == 0) continue;
    sa += a[i];
    sb += b[i];
  }
  if (!(sa.trace() > 0)) return Eigen::MatrixXd::Zero(3, m2);
  return sa.ldlt().solve(sb);
}

}  // namespace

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
  out.core = fit.shape.core;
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
void SummariseUncertainty(ProjectionUncertainty* uncertainty, model::CameraModel* m,
                          UncertaintyGrid* grid) {
  const double level = m->DefaultLevel();
  const model::CoverageIndex coverage = model::CoverageIndex::OfViews(m->views);
  uncertainty->rotation = RotationGain(*uncertainty, *m, coverage, 8.0);
  const ProjectionUncertainty& u = *uncertainty;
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
  s.uncertainty_rotation_deg = std::sqrt(u.RotationCovariance().trace() / 3) * 180 / M_PI;
  if (!covered.empty()) {
    s.uncertainty_covered_median = UpperMedian(covered);
    s.uncertainty_covered_max = *std::max_element(covered.begin(), covered.end());
  }
}

Eigen::Matrix2d ProjectionUncertainty::InGaugeFrame(const Eigen::Vector2d& u, double level) const {
  const Eigen::MatrixXd j = PixelRows(basis.Evaluate(Eigen::Vector3d(u.x(), u.y(), level)));
  return j * covariance * j.transpose();
}

Eigen::Matrix2d ProjectionUncertainty::AtU(const Eigen::Vector2d& u, double level,
                                           const Eigen::Matrix2d& dpdu) const {
  Eigen::MatrixXd j = PixelRows(basis.Evaluate(Eigen::Vector3d(u.x(), u.y(), level)));
  if (rotation.size() > 0) j -= RotationJacobian(core, u, dpdu) * rotation;
  return j * covariance * j.transpose();
}

Eigen::Matrix3d ProjectionUncertainty::RotationCovariance() const {
  if (rotation.size() == 0) return Eigen::Matrix3d::Zero();
  return rotation * covariance * rotation.transpose();
}

std::optional<double> ProjectionUncertainty::SigmaAt(const model::CameraModel& model,
                                                     const Eigen::Vector2d& pixel,
                                                     double level) const {
  const auto u = model.UnprojectToU(pixel, level);
  if (!u) return std::nullopt;
  Eigen::Matrix2d dpdu;
  model.Forward(*u, level, &dpdu);
  return std::sqrt(0.5 * AtU(*u, level, dpdu).trace());
}

}  // namespace orthocal::camera
