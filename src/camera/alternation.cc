#include "alternation.h"

#include <cmath>
#include <map>
#include <optional>
#include <utility>
#include <vector>

#include <Eigen/Cholesky>

#include "orthocal/core/error.h"
#include "orthocal/core/fixed_text.h"

namespace orthocal::camera {

void SolvePoses(std::vector<BoardView>* views, const LensFit& f) {
  const Lens lens = f.lens();
  ForEachUsedView(*views, [&](int v) {
    BoardView& view = (*views)[static_cast<size_t>(v)];
    view.pose = SolvePose(lens, view.Used(), view.pose);
  });
}

std::vector<double> PoseJacobians(const std::vector<BoardView>& views, const LensFit& f) {
  std::vector<double> out(12 * f.rows.size());
  std::map<int, size_t> first_row;
  for (size_t r = 0; r < f.rows.size(); ++r) first_row.emplace(f.rows[r].first, r);
  const Lens lens = f.lens();
  ForEachUsedView(views, [&](int v) {
    const BoardView& view = views[static_cast<size_t>(v)];
    const ViewCorners corners = view.Used();
    double pose[6];
    PoseArray(view.pose, pose);
    std::vector<double> residuals(2 * static_cast<size_t>(corners.size()));
    // The rows of a view are consecutive in f (FitLens walks the views in order).
    ViewResiduals(lens, corners, pose, residuals.data(), &out[12 * first_row.at(v)], nullptr);
  });
  return out;
}

// The coupled correction: a Gauss–Newton step on all poses with P eliminated. In the
// orthonormal basis the normal-equation block of P is (q + n)·I, so for each component k with
// basis values U and the gauge's projection I − Π_k:
//   S = Σ_k J_kᵀJ_k − B_kᵀ (I − Π_k) B_k / (q + n),  B_k = Uᵀ J_k,  g = Σ_k J_kᵀ r_k,
// and (S + λ diag S) δ = −g. The step is taken, P refitted, and kept when the RMS falls.
//
// With radial terms beyond the total degree, the lens has an axis of symmetry and the gauge's
// principal point is two more unknowns: where the axis meets the image. P's coefficients move
// with it by w_k = ∂c_k/∂pp_k = Aᵀ(AAᵀ)⁻¹e₀ (the first gauge row, in the unit-row scale the fit
// uses), so its columns are U w_k, their cross terms with the poses B_kᵀ w_k (Π_k w_k = w_k)
// and their diagonal n |w_k|². Without them a start whose principal point is a pixel off leaves
// the camera frame turned from the axis, which the radial terms cannot follow.
CoupledSystem BuildCoupledSystem(const std::vector<BoardView>& views, const LensFit& with_values,
                                 const Gauge& gauge, double q) {
  CoupledSystem out;
  for (const auto& [v, k] : with_values.rows) {
    if (!out.offset.count(v)) {
      out.offset[v] = 6 * static_cast<int>(out.order.size());
      out.order.push_back(v);
    }
  }
  out.free_axis = with_values.shape.radial > with_values.shape.degree;
  const int poses = out.poses = 6 * static_cast<int>(out.order.size());
  const int p = out.p = poses + (out.free_axis ? 2 : 0);
  const int m = static_cast<int>(with_values.fit.values.cols());
  const std::vector<double> jac = PoseJacobians(views, with_values);
  const double n = static_cast<double>(with_values.rows.size());
  const double denominator = q + n;
  // The gauge row's scale in the fit: the basis at (0, level).
  const double axis_row_norm =
      with_values.fit.basis.EvaluateDerivative(Eigen::Vector3d(0, 0, gauge.level), {0, 0, 0})
          .norm();
  Eigen::MatrixXd& s = out.s;
  Eigen::VectorXd& g = out.g;
  s = Eigen::MatrixXd::Zero(p, p);
  g = Eigen::VectorXd::Zero(p);
  for (int c = 0; c < 2; ++c) {
    Eigen::MatrixXd b = Eigen::MatrixXd::Zero(m, poses);
    for (size_t r = 0; r < with_values.rows.size(); ++r) {
      const int o = out.offset.at(with_values.rows[r].first);
      const Eigen::Map<const Eigen::Matrix<double, 1, 6>> j(&jac[12 * r + 6 * c]);
      // residual r = P − z = −e
      const double residual = -with_values.fit.residuals(static_cast<Eigen::Index>(r), c);
      s.block<6, 6>(o, o) += j.transpose() * j;
      g.segment<6>(o) += j.transpose() * residual;
      b.middleCols<6>(o) +=
          with_values.fit.values.row(static_cast<Eigen::Index>(r)).transpose() * j;
    }
    const Eigen::MatrixXd& a = with_values.fit.constraint_rows[static_cast<size_t>(c)];
    Eigen::MatrixXd nb = b;  // (I − Π) B
    if (a.rows() > 0) nb -= a.transpose() * (a * a.transpose()).ldlt().solve(a * b);
    s.topLeftCorner(poses, poses).noalias() -= b.transpose() * nb / denominator;
    Eigen::MatrixXd mk = Eigen::MatrixXd::Zero(m, p);
    mk.leftCols(poses) = -nb / denominator;
    if (out.free_axis && a.rows() > 0 && axis_row_norm > 0) {
      Eigen::VectorXd e0 = Eigen::VectorXd::Zero(a.rows());
      e0[0] = 1.0 / axis_row_norm;
      const Eigen::VectorXd w = a.transpose() * (a * a.transpose()).ldlt().solve(e0);
      const Eigen::VectorXd ur =
          -(with_values.fit.values.transpose() * with_values.fit.residuals.col(c));  // Uᵀ r
      const int k = poses + c;
      s.block(0, k, poses, 1) = b.transpose() * w;
      s.block(k, 0, 1, poses) = s.block(0, k, poses, 1).transpose();
      s(k, k) = n * w.squaredNorm();
      g[k] = w.dot(ur);
      mk.col(k) = w;
    }
    out.m.push_back(std::move(mk));
  }
  return out;
}

bool CoupledStep(std::vector<BoardView>* views, LensFit* f, Gauge* gauge, double q) {
  std::optional<LensFit> refit;
  const CoupledSystem system =
      BuildCoupledSystem(*views, WithValues(*f, *views, *gauge, q, &refit), *gauge, q);
  const std::vector<int>& order = system.order;
  const std::map<int, int>& offset = system.offset;
  const bool free_axis = system.free_axis;
  const Eigen::MatrixXd& s = system.s;
  const Eigen::VectorXd& g = system.g;
  const std::vector<BoardView> before = *views;
  const Gauge gauge_before = *gauge;
  const Eigen::VectorXd diagonal = s.diagonal();
  for (double lambda : {0.0, 1e-6, 1e-3, 1e-1}) {
    Eigen::MatrixXd damped = s;
    damped.diagonal() += lambda * diagonal;
    const Eigen::LDLT<Eigen::MatrixXd> ldlt(damped);
    if (ldlt.info() != Eigen::Success) continue;
    const Eigen::VectorXd delta = -ldlt.solve(g);
    if (!delta.allFinite()) continue;
    for (int v : order) {
      BoardView& view = (*views)[static_cast<size_t>(v)];
      view.pose.rotation += delta.segment<3>(offset.at(v));
      view.pose.translation += delta.segment<3>(offset.at(v) + 3);
    }
    if (free_axis) gauge->principal_point += delta.tail<2>();
    try {
      LensFit next = FitLens(*views, f->shape, *gauge, q, true);  // the next step's values
      if (next.rms < f->rms) {
        *f = std::move(next);
        return true;
      }
    } catch (const NumericalFailure&) {
      // P cannot be fitted at the stepped poses: a smaller step, or none
    }
    *views = before;
    *gauge = gauge_before;
  }
  return false;
}

LensFit Converge(std::vector<BoardView>* views, const LensShape& shape, Gauge* gauge,
                 const CameraCalibrationOptions& options, std::vector<double>* history,
                 bool* capped) {
  if (capped) *capped = true;
  LensFit fit = FitLens(*views, shape, *gauge, options.q, false);
  history->clear();
  history->push_back(fit.rms);
  bool coupled = false;
  for (int it = 0; it < options.max_iterations; ++it) {
    const double before = fit.rms;
    const Eigen::MatrixXd residuals_before = fit.fit.residuals;
    // The poses given P, then P given the poses, then the coupled correction of both (and the
    // axis). Once a coupled step has been taken, the next one starts from its poses: solving
    // each pose again first moves them by less than the step does (the RMS agrees to 1e-9 px
    // over the sets of docs/comparison.md) at a third of a turn's time.
    if (!coupled) {
      SolvePoses(views, fit);
      fit = FitLens(*views, shape, *gauge, options.q, true);
    }
    coupled = CoupledStep(views, &fit, gauge, options.q);
    history->push_back(fit.rms);
    // Converged when the RMS changes by less than the tolerance and no corner's fitted pixel
    // moves by more than 100 times it: near the minimum the RMS changes with the square of the
    // step, so the RMS alone stops while the projection still moves along a flat valley.
    const bool settled =
        residuals_before.rows() == fit.fit.residuals.rows() &&
        (residuals_before - fit.fit.residuals).cwiseAbs().maxCoeff() < 100 * options.tolerance_px;
    if (std::abs(before - fit.rms) < options.tolerance_px && settled) {
      if (capped) *capped = false;
      break;
    }
  }
  return fit;
}

void Converge(LensEstimate* e, const CameraCalibrationOptions& options, const Progress& say) {
  say("alternating: " + ShapeLabel(e->shape));
  bool capped = false;
  e->fit = Converge(&e->views, e->shape, &e->gauge, options, &e->history, &capped);
  if (capped) {
    const size_t n = e->history.size();
    const double change = n >= 2 ? std::abs(e->history[n - 1] - e->history[n - 2]) : 0.0;
    e->notes.push_back("the alternation at " + ShapeLabel(e->shape) + " stopped at its cap of " +
                       std::to_string(options.max_iterations) + " turns, the RMS still moving by " +
                       Fixed(change, 6) +
                       " px a turn: the poses are poorly determined (add views at other tilts) "
                       "or the start was far off");
  }
}

}  // namespace orthocal::camera
