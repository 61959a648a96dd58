#include "orthocal/camera/camera_calibration.h"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <exception>
#include <limits>
#include <map>
#include <optional>
#include <set>
#include <thread>

#include <Eigen/Cholesky>
#include <Eigen/Geometry>
#include <Eigen/QR>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>

#include "lens_residuals.h"
#include "opencv_initialisation.h"
#include "orthocal/calib/calibration.h"
#include "orthocal/calib/observations.h"
#include "orthocal/core/error.h"
#include "orthocal/core/monomials.h"
#include "orthocal/core/scattered_fit.h"
#include "orthocal/target/target_spec.h"

namespace orthocal::camera {
namespace {

using Clock = std::chrono::steady_clock;
using model::CoreProjection;

double MsSince(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

std::string Fixed(double v, int digits) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", digits, v);
  return buf;
}

// The fewest corners a view needs for its pose to be determined well.
constexpr int kMinViewCorners = 6;
// The pinhole core is a candidate while every ray is within this angle of the axis (beyond it
// tan θ stretches the periphery so far that a polynomial in it is poorly conditioned), and the
// start while every ray is within the second.
constexpr double kPinholeMaxAngle = 75.0 * M_PI / 180.0;
constexpr double kPinholeStartAngle = 55.0 * M_PI / 180.0;
// The fewest terms within this factor of the best cross-validation win: the closed-form estimate
// separates shapes to about a tenth of a percent on real sets, so a wider margin would give away
// accuracy for terms that cost nothing in held-out views.
constexpr double kFewerTermsTolerance = 1.0025;
// More outlier corners than this fraction at once means the model, not the corners, is wrong:
// none are excluded then.
constexpr double kMaxOutlierFraction = 0.05;

struct Observation {
  int capture = 0, tag = 0, corner = 0;
  int key = 0;  // the physical corner within its view (tag · 4 + corner), for split halves
  Eigen::Vector3d board = Eigen::Vector3d::Zero();
  double level = 1.0;
  Eigen::Vector2d pixel = Eigen::Vector2d::Zero();
  bool used = true;
};

struct View {
  std::string id;
  std::vector<std::string> images;
  std::vector<Observation> obs;
  model::ViewPose pose;
  bool excluded = false;
  std::string note;

  ViewCorners Used() const {
    ViewCorners c;
    for (const Observation& o : obs) {
      if (!o.used) continue;
      c.board.push_back(o.board);
      c.level.push_back(o.level);
      c.pixel.push_back(o.pixel);
    }
    return c;
  }
  int used_count() const {
    return static_cast<int>(
        std::count_if(obs.begin(), obs.end(), [](const Observation& o) { return o.used; }));
  }
};

int UsedPoints(const std::vector<View>& views) {
  int n = 0;
  for (const View& v : views) n += v.excluded ? 0 : v.used_count();
  return n;
}

// The gauge: P(0, 0, level) = principal point, ∂pixel_y/∂u1 = 0 there.
struct Gauge {
  Eigen::Vector2d principal_point = Eigen::Vector2d::Zero();
  double level = 1.0;
  std::vector<std::vector<PointConstraint>> Constraints() const {
    const Eigen::Vector3d x0(0, 0, level);
    return {{{x0, {0, 0, 0}, principal_point.x()}},
            {{x0, {0, 0, 0}, principal_point.y()}, {x0, {1, 0, 0}, 0.0}}};
  }
};

// What P is: its core projection and degrees. Every term of total degree ≤ `degree` over the scaled
// (u1, u2), and above that, up to `radial`, only the radial term of odd degree 2k + 1 along the
// component's own axis, t1·|t|^(2k) in pixel_x and t2·|t|^(2k) in pixel_y: what a rotationally
// symmetric lens adds at high order, at one term a degree where the full set adds g + 1. Each
// term times level^l, l ≤ level_degree.
struct LensShape {
  CoreProjection core = CoreProjection::kPinhole;
  int degree = 6, radial = 6, level_degree = 0;
  bool operator==(const LensShape& o) const {
    return core == o.core && degree == o.degree && radial == o.radial &&
           level_degree == o.level_degree;
  }
};

// The monomials P is written in: every term of total degree ≤ radial over (u1, u2).
ExponentSet LensExponents(int degree, int level_degree) {
  return calib::ComponentExponents({degree, degree, level_degree}, degree);
}
ExponentSet LensExponents(const LensShape& s) { return LensExponents(s.radial, s.level_degree); }

int LensTerms(int degree, int level_degree) {
  return (degree + 1) * (degree + 2) / 2 * (level_degree + 1);
}
int LensTerms(const LensShape& s) {
  int radial = 0;
  for (int g = s.degree + 1; g <= s.radial; ++g) radial += g % 2 == 1 ? 1 : 0;
  return ((s.degree + 1) * (s.degree + 2) / 2 + radial) * (s.level_degree + 1);
}

std::string ShapeLabel(const LensShape& s) {
  return model::CoreName(s.core) + " degree " + std::to_string(s.degree) +
         (s.radial > s.degree ? " + radial to " + std::to_string(s.radial) : "") +
         (s.level_degree ? ", level degree " + std::to_string(s.level_degree) : "");
}

std::string ShapeDegrees(const LensShape& s) {
  return std::to_string(s.degree) + (s.radial > s.degree ? "+r" + std::to_string(s.radial) : "");
}

// The rows R with R a = 0 that keep component k's terms of degree g in (degree, radial] radial:
// for each level power, the degree-g coefficients are a multiple of t_k·|t|^(g−1) (odd g) or
// vanish (even g). pixel_x gains t1·g1(|t|) and pixel_y t2·g2(|t|), as a lens symmetric about
// its axis does (an aspect ratio, no skew in the high orders); what is not symmetric lives in
// the full terms up to `degree`. (Letting pixel_x carry t2·|t|^(g−1) too held out worse on
// every set of docs/comparison.md.)
Eigen::MatrixXd RadialConstraints(const ExponentSet& e, const LensShape& s, int component) {
  std::vector<Eigen::VectorXd> rows;
  for (int l = 0; l <= s.level_degree; ++l) {
    for (int g = s.degree + 1; g <= s.radial; ++g) {
      // The degree-g monomials at this level power: t1^i t2^(g−i), i = 0..g.
      std::vector<int> index(static_cast<size_t>(g + 1));
      for (int i = 0; i <= g; ++i) index[static_cast<size_t>(i)] = *e.Find({i, g - i, l});
      Eigen::MatrixXd allowed(g + 1, g % 2 == 1 ? 1 : 0);
      if (g % 2 == 1) {
        const int k = (g - 1) / 2;
        allowed.setZero();
        double binomial = 1;
        for (int a = 0; a <= k; ++a) {
          // t1 · t1^(2a) t2^(2(k−a)) for pixel_x, t2 · t1^(2a) t2^(2(k−a)) for pixel_y
          allowed(component == 0 ? 2 * a + 1 : 2 * a, 0) = binomial;
          binomial = binomial * (k - a) / (a + 1);
        }
      }
      // The complement of the allowed span, orthonormal.
      Eigen::MatrixXd complement;
      if (allowed.cols() == 0) {
        complement = Eigen::MatrixXd::Identity(g + 1, g + 1);
      } else {
        Eigen::HouseholderQR<Eigen::MatrixXd> qr(allowed);
        const Eigen::MatrixXd q = qr.householderQ() * Eigen::MatrixXd::Identity(g + 1, g + 1);
        complement = q.rightCols(g + 1 - allowed.cols());
      }
      for (Eigen::Index c = 0; c < complement.cols(); ++c) {
        Eigen::VectorXd row = Eigen::VectorXd::Zero(e.size());
        for (int i = 0; i <= g; ++i) row[index[static_cast<size_t>(i)]] = complement(i, c);
        rows.push_back(row);
      }
    }
  }
  Eigen::MatrixXd out(static_cast<Eigen::Index>(rows.size()), e.size());
  for (size_t r = 0; r < rows.size(); ++r)
    out.row(static_cast<Eigen::Index>(r)) = rows[r].transpose();
  return out;
}

// The lens's scaling: isotropic about the axis in u (so that radial terms are radial), the
// level's range to [-1, 1].
AxisScaling LensScaling(const Eigen::MatrixXd& x) {
  double h = 0;
  for (Eigen::Index i = 0; i < x.rows(); ++i)
    h = std::max({h, std::abs(x(i, 0)), std::abs(x(i, 1))});
  const AxisScaling level = AxisScaling::FromPoints(x.col(2));
  return AxisScaling::FromCenterAndHalfRange(
      Eigen::Vector3d(0, 0, level.center()[0]),
      Eigen::Vector3d(h > 0 ? h : 1.0, h > 0 ? h : 1.0, level.half_range()[0]));
}

// P fitted to the used corners of the used views at their poses.
struct LensFit {
  LensShape shape;
  ScatteredFit fit;
  Eigen::MatrixXd x;                      // (u1, u2, level) of each row
  std::vector<std::pair<int, int>> rows;  // (view, observation) of each row
  double rms = 0;                         // Euclidean, per observation
  Lens lens() const { return Lens::Of(shape.core, fit.map); }
};

LensFit FitLens(const std::vector<View>& views, const LensShape& shape, const Gauge& gauge,
                double q, bool values) {
  LensFit out;
  out.shape = shape;
  const int n = UsedPoints(views);
  Eigen::MatrixXd x(n, 3), z(n, 2);
  int row = 0;
  for (size_t vi = 0; vi < views.size(); ++vi) {
    const View& v = views[vi];
    if (v.excluded) continue;
    const Eigen::Matrix3d r = v.pose.RotationMatrix();
    for (size_t k = 0; k < v.obs.size(); ++k) {
      const Observation& o = v.obs[k];
      if (!o.used) continue;
      const Eigen::Vector2d u = model::CoreFromPoint(shape.core, r * o.board + v.pose.translation);
      x.row(row) << u.x(), u.y(), o.level;
      z.row(row) << o.pixel.x(), o.pixel.y();
      out.rows.emplace_back(static_cast<int>(vi), static_cast<int>(k));
      ++row;
    }
  }
  if (!x.allFinite()) {
    throw InputError("a corner lies outside the " + model::CoreName(shape.core) +
                     " core at the current poses (behind the camera, or too far from the axis)");
  }
  ScatteredFitOptions options;
  options.q = q;
  options.constraints = gauge.Constraints();
  options.values = values;
  options.input_names = {"u1", "u2", "level"};
  options.output_names = {"pixel_x", "pixel_y"};
  const ExponentSet exponents = LensExponents(shape);
  if (shape.radial > shape.degree) {
    options.monomial_constraints = {RadialConstraints(exponents, shape, 0),
                                    RadialConstraints(exponents, shape, 1)};
  }
  out.fit = FitScattered(exponents, x, z, LensScaling(x), options);
  out.rms = std::sqrt(out.fit.residuals.squaredNorm() / std::max(1, n));
  out.x = std::move(x);
  return out;
}

// Runs work(i) for i in [0, count) on both cores; each call must depend on i alone, so that the
// result does not depend on the threads. An exception in any call is rethrown here.
template <class Work>
void ParallelFor(int count, const Work& work) {
  const int threads =
      std::max(1, std::min<int>(2, static_cast<int>(std::thread::hardware_concurrency())));
  std::vector<std::exception_ptr> failed(static_cast<size_t>(threads));
  auto part = [&](int first) {
    try {
      for (int i = first; i < count; i += threads) work(i);
    } catch (...) {
      failed[static_cast<size_t>(first)] = std::current_exception();
    }
  };
  std::vector<std::thread> pool;
  for (int t = 1; t < threads && t < count; ++t) pool.emplace_back(part, t);
  part(0);
  for (std::thread& t : pool) t.join();
  for (const std::exception_ptr& e : failed) {
    if (e) std::rethrow_exception(e);
  }
}

// Runs work(v) for every used view.
template <class Work>
void ForEachUsedView(const std::vector<View>& views, const Work& work) {
  std::vector<int> todo;
  for (size_t v = 0; v < views.size(); ++v) {
    if (!views[v].excluded) todo.push_back(static_cast<int>(v));
  }
  ParallelFor(static_cast<int>(todo.size()), [&](int i) { work(todo[static_cast<size_t>(i)]); });
}

// Poses given P, per view (Ceres).
void SolvePoses(std::vector<View>* views, const LensFit& f) {
  const Lens lens = f.lens();
  ForEachUsedView(*views, [&](int v) {
    View& view = (*views)[static_cast<size_t>(v)];
    view.pose = SolvePose(lens, view.Used(), view.pose);
  });
}

void PoseArray(const model::ViewPose& p, double* out) {
  for (int k = 0; k < 3; ++k) {
    out[k] = p.rotation[k];
    out[3 + k] = p.translation[k];
  }
}

// ∂P/∂pose of every used corner of every used view, in the rows of f: 2 rows per corner, 6
// columns (the corner's own view).
std::vector<double> PoseJacobians(const std::vector<View>& views, const LensFit& f) {
  std::vector<double> out(12 * f.rows.size());
  std::map<int, size_t> first_row;
  for (size_t r = 0; r < f.rows.size(); ++r) first_row.emplace(f.rows[r].first, r);
  const Lens lens = f.lens();
  ForEachUsedView(views, [&](int v) {
    const View& view = views[static_cast<size_t>(v)];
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
// The linearised joint problem at a fit (with values), P eliminated: the reduced normal matrix S
// over the poses (and the axis), the reduced gradient g, and per component the pieces that give
// P's change from the poses' (M below).
struct CoupledSystem {
  std::vector<int> order;     // used views
  std::map<int, int> offset;  // their parameter offset
  bool free_axis = false;
  int poses = 0, p = 0;
  Eigen::MatrixXd s;
  Eigen::VectorXd g;
  // Per component k: P's coefficients move by M_k δ for a step δ of the parameters (with P
  // refitted): M_k = [−(I − Π_k) B_k / (q + n) | w_k in the axis column of k].
  std::vector<Eigen::MatrixXd> m;
};

CoupledSystem BuildCoupledSystem(const std::vector<View>& views, const LensFit& with_values,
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

// The projection uncertainty at a converged fit (with values), for noise σ per component: with
// the parameters' covariance σ² S⁻¹ (S the reduced normal matrix), P's coefficients have
//   Cov(c_k, c_l) = σ² n / (q + n)² (I − Π_k) δ_kl + M_k σ² S⁻¹ M_lᵀ,
// the first term P's own noise at fixed poses, the second what the poses' noise moves it by (the
// two are uncorrelated: the reduced gradient is orthogonal to P's fit).
std::optional<ProjectionUncertainty> UncertaintyOf(const std::vector<View>& views,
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

bool CoupledStep(std::vector<View>* views, LensFit* f, Gauge* gauge, double q) {
  const LensFit with_values = FitLens(*views, f->shape, *gauge, q, true);
  const CoupledSystem system = BuildCoupledSystem(*views, with_values, *gauge, q);
  const std::vector<int>& order = system.order;
  const std::map<int, int>& offset = system.offset;
  const bool free_axis = system.free_axis;
  const Eigen::MatrixXd& s = system.s;
  const Eigen::VectorXd& g = system.g;
  const std::vector<View> before = *views;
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
      View& view = (*views)[static_cast<size_t>(v)];
      view.pose.rotation += delta.segment<3>(offset.at(v));
      view.pose.translation += delta.segment<3>(offset.at(v) + 3);
    }
    if (free_axis) gauge->principal_point += delta.tail<2>();
    try {
      LensFit next = FitLens(*views, f->shape, *gauge, q, false);
      if (next.rms < f->rms) {
        *f = std::move(next);
        return true;
      }
    } catch (const InputError&) {
    }
    *views = before;
    *gauge = gauge_before;
  }
  return false;
}

// Alternation at a fixed shape until the RMS changes by less than the tolerance. The views'
// poses are the start and receive the result.
LensFit Converge(std::vector<View>* views, const LensShape& shape, Gauge* gauge,
                 const CameraCalibrationOptions& options, std::vector<double>* history) {
  LensFit fit = FitLens(*views, shape, *gauge, options.q, false);
  history->clear();
  history->push_back(fit.rms);
  for (int it = 0; it < options.max_iterations; ++it) {
    const double before = fit.rms;
    const Eigen::MatrixXd residuals_before = fit.fit.residuals;
    SolvePoses(views, fit);                                  // the poses given P
    fit = FitLens(*views, shape, *gauge, options.q, false);  // P given the poses
    CoupledStep(views, &fit, gauge, options.q);  // the coupled correction (and the axis)
    history->push_back(fit.rms);
    // Converged when the RMS changes by less than the tolerance and no corner's fitted pixel
    // moves by more than 100 times it: near the minimum the RMS changes with the square of the
    // step, so the RMS alone stops while the projection still moves along a flat valley.
    const bool settled =
        residuals_before.rows() == fit.fit.residuals.rows() &&
        (residuals_before - fit.fit.residuals).cwiseAbs().maxCoeff() < 100 * options.tolerance_px;
    if (std::abs(before - fit.rms) < options.tolerance_px && settled) break;
  }
  return fit;
}

// Row indices of a fit, per view.
std::map<int, std::vector<int>> RowsByView(const LensFit& f) {
  std::map<int, std::vector<int>> out;
  for (size_t r = 0; r < f.rows.size(); ++r) out[f.rows[r].first].push_back(static_cast<int>(r));
  return out;
}

// An orthonormal basis of the null space of A (m × (m − rank)): the coefficient directions the
// gauge leaves free. With none, the identity.
Eigen::MatrixXd NullSpace(const Eigen::MatrixXd& a, int m) {
  if (a.rows() == 0) return Eigen::MatrixXd::Identity(m, m);
  Eigen::HouseholderQR<Eigen::MatrixXd> qr(a.transpose());
  const Eigen::MatrixXd q = qr.householderQ() * Eigen::MatrixXd::Identity(m, m);
  return q.rightCols(m - a.rows());
}

// Cross-validation by view in closed form at the fit's poses: each view's corners left out of P
// ((I − H_GG)⁻¹ e_G per component), its pose refitted (linearised) to the left-out prediction
// on half of its corners and scored on the other half, and the other way round. Returns the RMS
// per observation (Euclidean); +inf when a view alone determines part of P.
double ViewCrossValidation(const std::vector<View>& views, const LensFit& f, double q) {
  const double denominator = q + static_cast<double>(f.rows.size());
  const std::vector<double> jac = PoseJacobians(views, f);
  double sum2 = 0;
  int count = 0;
  // Per component, B = U N: the basis at the points within the gauge's free directions. The
  // constrained hat matrix is H = B Bᵀ / (q + n), and by Woodbury
  // (I − H_GG)⁻¹ e_G = e_G + B_G ((q + n) I − B_Gᵀ B_G)⁻¹ B_Gᵀ e_G: a solve of the size of P, not
  // of the view.
  const int m = static_cast<int>(f.fit.values.cols());
  const std::array<Eigen::MatrixXd, 2> b = {f.fit.values * NullSpace(f.fit.constraint_rows[0], m),
                                            f.fit.values * NullSpace(f.fit.constraint_rows[1], m)};
  for (const auto& [vi, rows] : RowsByView(f)) {
    const int k = static_cast<int>(rows.size());
    Eigen::MatrixXd r(k, 2);  // left-out residuals z − P̃
    for (int c = 0; c < 2; ++c) {
      const Eigen::Index mc = b[static_cast<size_t>(c)].cols();
      Eigen::MatrixXd bg(k, mc);
      Eigen::VectorXd e(k);
      for (int i = 0; i < k; ++i) {
        bg.row(i) = b[static_cast<size_t>(c)].row(rows[static_cast<size_t>(i)]);
        e[i] = f.fit.residuals(rows[static_cast<size_t>(i)], c);
      }
      Eigen::MatrixXd inner = -bg.transpose() * bg;
      inner.diagonal().array() += denominator;
      const Eigen::LLT<Eigen::MatrixXd> llt(inner);
      if (llt.info() != Eigen::Success || llt.rcond() < 1e-12)
        return std::numeric_limits<double>::infinity();
      r.col(c) = e + bg * llt.solve(bg.transpose() * e);
    }
    const Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, 6, Eigen::RowMajor>> j(
        &jac[12 * rows.front()], 2 * k, 6);
    // Halves by physical corner: the same corner at several levels stays in one half.
    const View& v = views[static_cast<size_t>(vi)];
    std::vector<int> keys;
    for (int row : rows)
      keys.push_back(v.obs[static_cast<size_t>(f.rows[static_cast<size_t>(row)].second)].key);
    std::vector<int> sorted = keys;
    std::sort(sorted.begin(), sorted.end());
    sorted.erase(std::unique(sorted.begin(), sorted.end()), sorted.end());
    std::vector<int> half(static_cast<size_t>(k));
    for (int i = 0; i < k; ++i) {
      half[static_cast<size_t>(i)] =
          static_cast<int>(
              std::lower_bound(sorted.begin(), sorted.end(), keys[static_cast<size_t>(i)]) -
              sorted.begin()) %
          2;
    }
    for (int fit_half = 0; fit_half < 2; ++fit_half) {
      std::vector<int> fit_rows, score_rows;
      for (int i = 0; i < k; ++i)
        (half[static_cast<size_t>(i)] == fit_half ? fit_rows : score_rows).push_back(i);
      if (fit_rows.size() < 3 || score_rows.empty()) continue;
      Eigen::MatrixXd jf(2 * fit_rows.size(), 6);
      Eigen::VectorXd rf(2 * fit_rows.size());
      for (size_t i = 0; i < fit_rows.size(); ++i) {
        for (int c = 0; c < 2; ++c) {
          jf.row(static_cast<Eigen::Index>(2 * i + c)) = j.row(2 * fit_rows[i] + c);
          rf[static_cast<Eigen::Index>(2 * i + c)] = r(fit_rows[i], c);
        }
      }
      // r = z − P̃, and P̃ moves by J δ with the pose: δ minimises |r − J δ| on the fit half.
      const Eigen::VectorXd delta = jf.colPivHouseholderQr().solve(rf);
      for (int i : score_rows) {
        const double dx = r(i, 0) - j.row(2 * i).dot(delta);
        const double dy = r(i, 1) - j.row(2 * i + 1).dot(delta);
        sum2 += dx * dx + dy * dy;
        ++count;
      }
    }
  }
  return count ? std::sqrt(sum2 / count) : std::numeric_limits<double>::infinity();
}

// The largest angle of a used corner's ray from the axis, at the views' poses.
double WidestRay(const std::vector<View>& views) {
  double widest = 0;
  for (const View& v : views) {
    if (v.excluded) continue;
    const Eigen::Matrix3d r = v.pose.RotationMatrix();
    for (const Observation& o : v.obs) {
      if (!o.used) continue;
      const Eigen::Vector3d p = r * o.board + v.pose.translation;
      widest = std::max(widest, std::atan2(std::hypot(p.x(), p.y()), p.z()));
    }
  }
  return widest;
}

// The lens shapes the search tries, at fixed poses. With `around`, only the neighbours of that
// shape (its core, degree ± 1, radial degree ± 2); otherwise every allowed core at five shapes,
// then the cores within 3 % of the best with every total degree (up to 7, and beyond while it
// helps) and radial extensions of the low degrees (until two in a row bring nothing), then the
// level degrees. The
// fewest terms within 0.25 % of the best error win.
LensShape SearchShape(const std::vector<View>& views, const Gauge& gauge,
                      const CameraCalibrationOptions& options, int max_level_degree,
                      const LensShape& start, const std::optional<LensShape>& around,
                      std::vector<CameraDegreeTrial>* trials) {
  constexpr int kMaxRadial = 11;
  const int points = UsedPoints(views);
  std::vector<CoreProjection> cores;
  if (options.core) {
    cores = {*options.core};
  } else if (around) {
    cores = {around->core};
  } else {
    if (WidestRay(views) < kPinholeMaxAngle) cores.push_back(CoreProjection::kPinhole);
    cores.push_back(CoreProjection::kEquidistant);
    cores.push_back(CoreProjection::kStereographic);
  }
  std::vector<int> levels;
  for (int k = 0; k <= max_level_degree; ++k) {
    if (!options.level_degree || k == *options.level_degree) levels.push_back(k);
  }
  std::map<std::tuple<int, int, int, int>, double> tried;
  LensShape best = start;
  if (std::find(levels.begin(), levels.end(), best.level_degree) == levels.end())
    best.level_degree = levels.front();
  double best_score = std::numeric_limits<double>::infinity();
  auto allowed = [&](const LensShape& s) {
    if (options.degree && s.degree != *options.degree) return false;
    if (options.radial_degree && s.radial != std::max(s.degree, *options.radial_degree))
      return false;
    return s.degree >= 1 && s.degree <= std::max(options.max_degree, options.degree.value_or(0)) &&
           s.radial >= s.degree && s.radial <= std::max(kMaxRadial, s.degree);
  };
  auto key_of = [](const LensShape& s) {
    return std::make_tuple(static_cast<int>(s.core), s.degree, s.radial, s.level_degree);
  };
  auto evaluate = [&](const LensShape& s) {
    if (LensTerms(s) * 4 > points) return std::numeric_limits<double>::infinity();
    try {
      return ViewCrossValidation(views, FitLens(views, s, gauge, options.q, true), options.q);
    } catch (const InputError&) {
      return std::numeric_limits<double>::infinity();
    }
  };
  // Scores computed ahead, on both cores, for shapes the search is about to consider; consider()
  // takes them from here in its own order, so the trials and the choice do not depend on threads.
  std::map<std::tuple<int, int, int, int>, double> ahead;
  auto prefetch = [&](const std::vector<LensShape>& shapes) {
    std::vector<LensShape> todo;
    for (const LensShape& s : shapes) {
      if (allowed(s) && !tried.count(key_of(s)) && !ahead.count(key_of(s))) {
        todo.push_back(s);
        ahead[key_of(s)] = std::numeric_limits<double>::infinity();
      }
    }
    std::vector<double> scores(todo.size());
    ParallelFor(static_cast<int>(todo.size()), [&](int i) {
      scores[static_cast<size_t>(i)] = evaluate(todo[static_cast<size_t>(i)]);
    });
    for (size_t i = 0; i < todo.size(); ++i) ahead[key_of(todo[i])] = scores[i];
  };
  auto consider = [&](LensShape s) {
    if (!allowed(s)) return std::numeric_limits<double>::infinity();
    const auto key = key_of(s);
    if (!tried.count(key)) {
      const auto found = ahead.find(key);
      const double score = found != ahead.end() ? found->second : evaluate(s);
      tried[key] = score;
      if (std::isfinite(score))
        trials->push_back({s.core, s.degree, s.radial, s.level_degree, LensTerms(s), score});
    }
    const double score = tried[key];
    if (score < best_score) best_score = score, best = s;
    return score;
  };
  // Explicit degrees are candidates of their own.
  const int fixed_degree = options.degree.value_or(0);
  const int fixed_radial =
      options.radial_degree ? std::max(fixed_degree, *options.radial_degree) : fixed_degree;
  for (int round = 0; round < 2; ++round) {
    const int k = best.level_degree;
    if (around) {
      std::vector<LensShape> near;
      for (int d = around->degree - 1; d <= around->degree + 1; ++d) {
        for (int r = around->radial - 2; r <= around->radial + 2; r += 2)
          near.push_back({around->core, d, std::max(d, r), k});
      }
      prefetch(near);
      for (int d = around->degree - 1; d <= around->degree + 1; ++d) {
        for (int r = around->radial - 2; r <= around->radial + 2; r += 2)
          consider({around->core, d, std::max(d, r), k});
      }
    } else if (fixed_degree > 0) {
      std::vector<LensShape> fixed;
      for (CoreProjection core : cores) fixed.push_back({core, fixed_degree, fixed_radial, k});
      prefetch(fixed);
      for (CoreProjection core : cores) consider({core, fixed_degree, fixed_radial, k});
    } else {
      // Every core at a few shapes first; the cores within 3 % of the best go on to the full scan
      // (the core matters by whole factors where it matters at all).
      std::vector<CoreProjection> kept;
      if (cores.size() > 1) {
        std::map<CoreProjection, double> sampled;
        const std::vector<std::pair<int, int>> samples = {{3, 3}, {5, 5}, {7, 7}, {3, 7}, {1, 9}};
        std::vector<LensShape> sample_shapes;
        for (CoreProjection core : cores) {
          for (const auto& [d, r] : samples) sample_shapes.push_back({core, d, r, k});
        }
        prefetch(sample_shapes);
        for (CoreProjection core : cores) {
          sampled[core] = std::numeric_limits<double>::infinity();
          for (const auto& [d, r] : samples) {
            sampled[core] = std::min(sampled[core], consider({core, d, r, k}));
          }
        }
        for (CoreProjection core : cores) {
          if (sampled[core] <= 1.03 * best_score) kept.push_back(core);
        }
      } else {
        kept = cores;
      }
      std::map<CoreProjection, double> core_best;
      std::map<CoreProjection, int> core_best_degree;
      std::vector<LensShape> scan;  // degrees up to 7 are always scanned
      for (CoreProjection core : kept) {
        for (int d = 1; d <= std::min(7, options.max_degree); ++d) scan.push_back({core, d, d, k});
      }
      prefetch(scan);
      for (CoreProjection core : kept) {
        core_best[core] = std::numeric_limits<double>::infinity();
        for (int d = 1; d <= options.max_degree; ++d) {
          if (d > 7 && d - core_best_degree[core] > 4) break;
          const double score = consider({core, d, d, k});
          if (score < core_best[core]) core_best[core] = score, core_best_degree[core] = d;
        }
      }
      std::vector<LensShape>
          extensions;  // the first two radial degrees of each line are always tried
      for (CoreProjection core : kept) {
        if (!(core_best[core] <= 3 * best_score)) continue;
        for (int d = 1; d <= std::min(5, core_best_degree[core]); ++d) {
          const int r0 = d + 1 + (d % 2 == 0 ? 0 : 1);
          extensions.push_back({core, d, r0, k});
          extensions.push_back({core, d, r0 + 2, k});
        }
      }
      prefetch(extensions);
      for (CoreProjection core : kept) {
        if (!(core_best[core] <= 3 * best_score)) continue;
        for (int d = 1; d <= std::min(5, core_best_degree[core]); ++d) {
          double line_best = tried.count({static_cast<int>(core), d, d, k})
                                 ? tried[{static_cast<int>(core), d, d, k}]
                                 : std::numeric_limits<double>::infinity();
          int misses = 0;
          for (int r = d + 1 + (d % 2 == 0 ? 0 : 1); r <= kMaxRadial && misses < 2; r += 2) {
            const double score = consider({core, d, r, k});
            if (score < line_best)
              line_best = score, misses = 0;
            else
              ++misses;
          }
        }
      }
    }
    std::vector<LensShape> level_shapes;
    for (int level : levels) level_shapes.push_back({best.core, best.degree, best.radial, level});
    prefetch(level_shapes);
    for (int level : levels) consider({best.core, best.degree, best.radial, level});
    if (best.level_degree == k) break;
  }
  if (!std::isfinite(best_score)) {
    if (options.degree) {
      throw InputError("degree " + std::to_string(*options.degree) +
                       " cannot be fitted to these views: with any one of them left out, " +
                       "the others do not determine its terms; lower it or add views");
    }
    throw InputError("too few corners to fit the lens (" + std::to_string(points) +
                     " observations); add views or lower the degree");
  }
  LensShape choice = best;
  for (const auto& [key, score] : tried) {
    const LensShape s{static_cast<CoreProjection>(std::get<0>(key)), std::get<1>(key),
                      std::get<2>(key), std::get<3>(key)};
    if (score <= kFewerTermsTolerance * best_score && LensTerms(s) < LensTerms(choice)) choice = s;
  }
  return choice;
}

double Median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::nth_element(v.begin(), v.begin() + static_cast<long>(v.size() / 2), v.end());
  return v[v.size() / 2];
}

// Per-view RMS (Euclidean, per observation) of a fit.
std::map<int, double> ViewRms(const LensFit& f) {
  std::map<int, double> out;
  for (const auto& [vi, rows] : RowsByView(f)) {
    double s = 0;
    for (int r : rows) s += f.fit.residuals.row(r).squaredNorm();
    out[vi] = std::sqrt(s / static_cast<double>(rows.size()));
  }
  return out;
}

// Outlier views, or else outlier corners, of a converged fit (with basis values). Marks them and
// returns how many were found.
int MarkOutliers(std::vector<View>* views, const detect::ManifestDetection& detections,
                 const LensFit& f, const CameraCalibrationOptions& options,
                 std::vector<model::Outlier>* outliers, std::vector<std::string>* notes) {
  int found = 0;
  // Views far beyond the rest.
  const std::map<int, double> rms = ViewRms(f);
  std::vector<double> all;
  for (const auto& [v, r] : rms) all.push_back(r);
  const double median = Median(all);
  std::vector<double> deviation;
  for (double r : all) deviation.push_back(std::abs(r - median));
  const double spread = 1.4826 * Median(deviation);
  for (const auto& [vi, r] : rms) {
    View& v = (*views)[static_cast<size_t>(vi)];
    if (all.size() >= 4 && r > 3 * median && r > median + 10 * spread) {
      v.excluded = true;
      v.note = "excluded: RMS " + Fixed(r, 3) + " px, beyond 3x the median view's " +
               Fixed(median, 3) + " px";
      notes->push_back("view " + v.id + " " + v.note);
      ++found;
    }
  }
  if (found > 0) return found;  // refit without them before judging single corners
  // Single corners: residuals over their own spread under the gauge, e / sqrt(1 − h), per
  // component.
  const double denominator = options.q + static_cast<double>(f.rows.size());
  Eigen::MatrixXd student(static_cast<Eigen::Index>(f.rows.size()), 2);
  for (int c = 0; c < 2; ++c) {
    const Eigen::MatrixXd& a = f.fit.constraint_rows[static_cast<size_t>(c)];
    const Eigen::MatrixXd ua = f.fit.values * a.transpose();
    const Eigen::MatrixXd w = (a * a.transpose()).ldlt().solve(ua.transpose());
    for (Eigen::Index i = 0; i < student.rows(); ++i) {
      const double h = (f.fit.values.row(i).squaredNorm() - ua.row(i).dot(w.col(i))) / denominator;
      student(i, c) = h < 1 - 1e-12 ? f.fit.residuals(i, c) / std::sqrt(1 - h) : 0.0;
    }
  }
  for (int c = 0; c < 2; ++c) {
    std::vector<double> a(static_cast<size_t>(student.rows()));
    for (Eigen::Index i = 0; i < student.rows(); ++i)
      a[static_cast<size_t>(i)] = std::abs(student(i, c));
    const double sigma = 1.4826 * Median(a);
    if (!(sigma > 0)) continue;
    for (size_t r = 0; r < f.rows.size(); ++r) {
      const Eigen::Index i = static_cast<Eigen::Index>(r);
      if (std::abs(student(i, c)) <= options.outlier_sigma * sigma) continue;
      View& v = (*views)[static_cast<size_t>(f.rows[r].first)];
      Observation& o = v.obs[static_cast<size_t>(f.rows[r].second)];
      if (!o.used) continue;
      o.used = false;
      model::Outlier x;
      x.component = c == 0 ? "pixel_x" : "pixel_y";
      x.image = detections.captures[static_cast<size_t>(o.capture)].image;
      x.tag_id = o.tag;
      x.corner = o.corner;
      x.board_x = o.board.x();
      x.board_y = o.board.y();
      x.level = o.level;
      x.loo_residual = student(i, c);
      x.sigma = sigma;
      outliers->push_back(x);
      ++found;
    }
  }
  // A view left with too few corners goes too.
  for (View& v : *views) {
    if (!v.excluded && v.used_count() < kMinViewCorners) {
      v.excluded = true;
      v.note = "excluded: fewer than " + std::to_string(kMinViewCorners) +
               " corners left after the outliers";
      notes->push_back("view " + v.id + " " + v.note);
    }
  }
  return found;
}

// One component of a 2-output map as a calib.json component.
model::ModelComponent Component(const PolynomialMap& map, int k, const std::string& name,
                                const std::string& unit, const std::vector<std::string>& inputs,
                                std::vector<int> degrees, int total) {
  model::ModelComponent c;
  c.name = name;
  c.unit = unit;
  c.map = PolynomialMap(map.exponents(), map.scaling(), map.coefficients().col(k), inputs, {name});
  c.degrees = std::move(degrees);
  c.board_total = total;
  c.basis = "general";
  return c;
}

// A grid of pixels over the frame, `step` px apart.
std::vector<Eigen::Vector2d> FrameGrid(int width, int height, double step) {
  std::vector<Eigen::Vector2d> out;
  for (double y = 0.5 * step; y < height; y += step) {
    for (double x = 0.5 * step; x < width; x += step) out.emplace_back(x - 0.5, y - 0.5);
  }
  return out;
}

// The inverse Q: (pixel_x, pixel_y, level) → (u1, u2), fitted on the forward estimates ŷ = P̂(u)
// (conclusion 3) at u points that fill the views' coverage: the observed u and a grid over the
// views' hulls of them (the observed corners alone leave gaps between the tags, where a high
// degree would swing). The degree is the lowest whose round trip |P̂(Q(ŷ)) − ŷ| stays within
// 0.01 px on a second grid, offset by half a step, or else the one of lowest RMS there (from two
// below the forward degree, until three degrees in a row bring nothing). Q need only start
// Newton's method well; Newton makes the unprojection exact. A strong barrel lens in the pinhole
// core has a nearly singular inverse (its radial map flattens out before the corners), which no
// global polynomial follows closely: there Q alone is a start, not an answer.
ScatteredFit FitInverse(const LensFit& forward, int max_degree, int* degree_out) {
  const Eigen::Index n = forward.x.rows();
  // Each view's u hull, at each of its levels.
  std::map<int, std::vector<Eigen::Vector2d>> u_of_view;
  std::map<int, std::set<double>> levels_of_view;
  for (Eigen::Index i = 0; i < n; ++i) {
    const int v = forward.rows[static_cast<size_t>(i)].first;
    u_of_view[v].emplace_back(forward.x(i, 0), forward.x(i, 1));
    levels_of_view[v].insert(forward.x(i, 2));
  }
  std::vector<std::vector<Eigen::Vector2d>> hulls;
  std::vector<const std::set<double>*> hull_levels;
  for (const auto& [v, points] : u_of_view) {
    hulls.push_back(model::ConvexHull(points));
    hull_levels.push_back(&levels_of_view.at(v));
  }
  std::vector<model::CoverageIndex> per_hull;
  for (const auto& h : hulls) per_hull.emplace_back(std::vector<std::vector<Eigen::Vector2d>>{h});
  const AxisScaling& s = forward.fit.map.scaling();
  const Eigen::Vector2d lo = (s.center() - s.half_range()).head<2>(),
                        hi = (s.center() + s.half_range()).head<2>();
  const double step = std::max(hi.x() - lo.x(), hi.y() - lo.y()) / 60.0;
  std::vector<Eigen::Vector3d> fit_u, check_u;
  for (Eigen::Index i = 0; i < n; ++i)
    fit_u.emplace_back(forward.x(i, 0), forward.x(i, 1), forward.x(i, 2));
  for (int grid = 0; grid < 2; ++grid) {
    const double offset = grid == 0 ? 0.0 : 0.5 * step;
    for (double a = lo.x() + offset; a <= hi.x(); a += step) {
      for (double b = lo.y() + offset; b <= hi.y(); b += step) {
        std::set<double> levels;
        for (size_t h = 0; h < hulls.size(); ++h) {
          if (per_hull[h].Inside(Eigen::Vector2d(a, b)))
            levels.insert(hull_levels[h]->begin(), hull_levels[h]->end());
        }
        for (double level : levels) (grid == 0 ? fit_u : check_u).emplace_back(a, b, level);
      }
    }
  }
  auto forward_estimates = [&](const std::vector<Eigen::Vector3d>& u, Eigen::MatrixXd* y,
                               Eigen::MatrixXd* target) {
    y->resize(static_cast<Eigen::Index>(u.size()), 3);
    target->resize(static_cast<Eigen::Index>(u.size()), 2);
    for (size_t i = 0; i < u.size(); ++i) {
      const Eigen::VectorXd p = forward.fit.map.Evaluate(u[i]);
      y->row(static_cast<Eigen::Index>(i)) << p[0], p[1], u[i].z();
      target->row(static_cast<Eigen::Index>(i)) << u[i].x(), u[i].y();
    }
  };
  Eigen::MatrixXd y, target, y_check, target_check;
  forward_estimates(fit_u, &y, &target);
  forward_estimates(check_u, &y_check, &target_check);
  ScatteredFitOptions options;
  options.input_names = {"pixel_x", "pixel_y", "level"};
  options.output_names = {"u1", "u2"};
  std::optional<ScatteredFit> best;
  double best_max = std::numeric_limits<double>::infinity();
  int since_best = 0;
  for (int d = std::max(3, forward.shape.radial - 2); d <= max_degree && since_best < 3; ++d) {
    if (LensTerms(d, forward.shape.level_degree) * 4 > y.rows()) break;
    ScatteredFit q;
    try {
      q = FitScattered(LensExponents(d, forward.shape.level_degree), y, target,
                       AxisScaling::FromPoints(y), options);
    } catch (const InputError&) {
      break;
    }
    Eigen::MatrixXd u_back(y_check.rows(), 3);
    u_back.leftCols(2) = q.map.EvaluateRows(y_check);
    u_back.col(2) = y_check.col(2);
    const Eigen::MatrixXd p = forward.fit.map.EvaluateRows(u_back);
    const Eigen::VectorXd error = (p - y_check.leftCols(2)).rowwise().norm();
    const double worst = error.size() ? error.maxCoeff() : 0.0;
    const double rms =
        error.size() ? std::sqrt(error.squaredNorm() / static_cast<double>(error.size())) : 0.0;
    if (rms < best_max) {
      best_max = rms;
      best = std::move(q);
      *degree_out = d;
      since_best = 0;
    } else {
      ++since_best;
    }
    if (worst < 0.01) break;
  }
  if (!best) throw InputError("too few corners to fit the inverse of the lens; add views");
  return std::move(*best);
}

// Data from detections: one View per pose id, in order of first appearance.
std::vector<View> ViewsOf(const detect::ManifestDetection& detections) {
  const std::vector<std::string> ids = calib::ViewIds(detections);
  std::vector<View> views(ids.size());
  for (size_t v = 0; v < ids.size(); ++v) views[v].id = ids[v];
  for (const detect::CaptureDetection& c : detections.captures) {
    View& v = views[static_cast<size_t>(std::find(ids.begin(), ids.end(), c.pose) - ids.begin())];
    v.images.push_back(c.image);
  }
  for (const calib::CornerObservation& k : calib::CornerObservations(detections)) {
    Observation o;
    o.capture = k.capture;
    o.tag = k.tag;
    o.corner = k.corner;
    o.key = k.tag * 4 + k.corner;
    o.board = Eigen::Vector3d(k.board_x, k.board_y, k.board_z);
    o.level = k.level;
    o.pixel = Eigen::Vector2d(k.pixel_x, k.pixel_y);
    views[static_cast<size_t>(k.view)].obs.push_back(o);
  }
  return views;
}

// True when the view's board points do not all lie on one line.
bool SpansThePlane(const View& v) {
  if (v.obs.size() < 3) return false;
  const Eigen::Vector3d a = v.obs.front().board;
  double extent = 0;
  Eigen::Vector3d far = a;
  for (const Observation& o : v.obs) {
    if ((o.board - a).norm() > extent) extent = (o.board - a).norm(), far = o.board;
  }
  if (!(extent > 0)) return false;
  const Eigen::Vector3d dir = (far - a) / extent;
  for (const Observation& o : v.obs) {
    if ((o.board - a).cross(dir).norm() > 1e-3 * extent) return true;
  }
  return false;
}

// |P_b(u) − pixel| over a grid of the covered frame, u = model a's unprojection of each pixel.
std::pair<double, double> ProjectionDifference(const model::CameraModel& a, const PolynomialMap& b,
                                               double level) {
  double sum2 = 0, worst = 0;
  int n = 0;
  const model::CoverageIndex coverage = model::CoverageIndex::OfViews(a.views);
  for (const Eigen::Vector2d& p : FrameGrid(a.width, a.height, 8.0)) {
    if (!coverage.Inside(p)) continue;
    const auto u = a.UnprojectToU(p, level);
    if (!u) continue;
    const Eigen::VectorXd q = b.Evaluate(Eigen::Vector3d(u->x(), u->y(), level));
    const double d = std::hypot(q[0] - p.x(), q[1] - p.y());
    sum2 += d * d;
    worst = std::max(worst, d);
    ++n;
  }
  return {n ? std::sqrt(sum2 / n) : 0.0, worst};
}

// The lens of a camera model's two forward components as one two-output map.
PolynomialMap LensMapOf(const model::CameraModel& m) {
  const PolynomialMap& px = m.forward[0].map;
  Eigen::MatrixXd a(px.exponents().size(), 2);
  a.col(0) = px.coefficients().col(0);
  a.col(1) = m.forward[1].map.coefficients().col(0);
  return PolynomialMap(px.exponents(), px.scaling(), a);
}

// The summary over the covered frame: coverage, and the inverse's round trip alone and with
// Newton.
void SummariseFrame(model::CameraModel* m) {
  model::CameraSummary& s = m->summary;
  const model::CoverageIndex coverage = model::CoverageIndex::OfViews(m->views);
  const std::vector<Eigen::Vector2d> grid = FrameGrid(m->width, m->height, 4.0);
  int covered = 0;
  for (const Eigen::Vector2d& p : grid) covered += coverage.Inside(p) ? 1 : 0;
  s.coverage = grid.empty() ? 0.0 : static_cast<double>(covered) / static_cast<double>(grid.size());
  double sum2 = 0, worst = 0, newton = 0;
  int count = 0;
  const double level = m->DefaultLevel();
  for (const Eigen::Vector2d& p :
       FrameGrid(m->width, m->height, std::max(2.0, std::min(m->width, m->height) / 120.0))) {
    if (!coverage.Inside(p)) continue;
    const double d = (m->Forward(m->InverseApprox(p, level), level) - p).norm();
    sum2 += d * d;
    worst = std::max(worst, d);
    const auto u = m->UnprojectToU(p, level);
    newton = std::max(
        newton, u ? (m->Forward(*u, level) - p).norm() : std::numeric_limits<double>::infinity());
    ++count;
  }
  s.round_trip_rms = count ? std::sqrt(sum2 / count) : 0.0;
  s.round_trip_max = worst;
  s.newton_max = newton;
}

}  // namespace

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
    s.uncertainty_covered_median = Median(covered);
    s.uncertainty_covered_max = *std::max_element(covered.begin(), covered.end());
  }
}

Initialisation ParseInitialisation(const std::string& text, const std::string& field) {
  if (text == "auto") return Initialisation::kAuto;
  if (text == "rational") return Initialisation::kRational;
  if (text == "fisheye") return Initialisation::kFisheye;
  throw InputError(field + " '" + text + "': give auto, rational or fisheye");
}

std::vector<std::string> CameraViews(const detect::ManifestDetection& detections) {
  return calib::ViewIds(detections);
}

CameraCalibration CalibrateCamera(const detect::ManifestDetection& detections,
                                  const CameraCalibrationOptions& options,
                                  const std::function<void(const std::string&)>& progress) {
  auto say = [&](const std::string& m) {
    if (progress) progress(m);
  };
  if (!(options.q >= 0) || !std::isfinite(options.q))
    throw InputError("q must be a finite number ≥ 0 (the prior's weight in observations)");
  if (!(options.outlier_sigma >= 0) || !std::isfinite(options.outlier_sigma)) {
    throw InputError("outlier_sigma must be a finite number ≥ 0 (0 keeps every corner and view)");
  }
  if (options.degree && (*options.degree < 1 || *options.degree > 20))
    throw InputError("degree must be 1..20");
  if (options.level_degree && (*options.level_degree < 0 || *options.level_degree > 4))
    throw InputError("level degree must be 0..4");
  if (options.max_degree < 1 || options.max_degree > 20)
    throw InputError("max degree must be 1..20");
  if (detections.captures.empty()) throw InputError(detections.manifest + ": no captures");
  const auto t_start = Clock::now();
  CameraCalibration out;
  model::CameraModel& m = out.model;
  m.manifest = detections.manifest;
  m.source = detections.manifest;
  m.width = detections.captures.front().width;
  m.height = detections.captures.front().height;
  m.bit_depth = detections.captures.front().bit_depth;
  m.target_json = target::ToJson(detections.target);
  m.board_units = detections.target.units;
  m.q = options.q;
  for (const detect::CaptureDetection& c : detections.captures) {
    if (c.width != m.width || c.height != m.height) {
      throw InputError(c.image + ": " + std::to_string(c.width) + "x" + std::to_string(c.height) +
                       " but " + detections.captures.front().image + " is " +
                       std::to_string(m.width) + "x" + std::to_string(m.height) +
                       "; one calibration needs one camera and image size");
    }
    if (std::find(m.levels.begin(), m.levels.end(), c.level) == m.levels.end())
      m.levels.push_back(c.level);
  }
  std::sort(m.levels.begin(), m.levels.end());

  std::vector<View> views = ViewsOf(detections);
  for (View& v : views) {
    for (const Observation& o : v.obs) {
      if (o.board.z() != 0.0) {
        throw InputError(detections.manifest + ": view " + v.id +
                         " has a board point with board_z " + std::to_string(o.board.z()) +
                         "; the OpenCV initialisation needs a flat target (board_z = 0)");
      }
    }
    if (static_cast<int>(v.obs.size()) < kMinViewCorners || !SpansThePlane(v)) {
      v.excluded = true;
      v.note = "excluded: " + std::to_string(v.obs.size()) + " corners" +
               (static_cast<int>(v.obs.size()) < kMinViewCorners
                    ? " (a pose needs " + std::to_string(kMinViewCorners) + ")"
                    : ", all on one line");
      out.notes.push_back("view " + v.id + " " + v.note);
    }
  }
  std::vector<int> usable;
  for (size_t v = 0; v < views.size(); ++v) {
    if (!views[v].excluded) usable.push_back(static_cast<int>(v));
  }
  if (usable.size() < 2) {
    throw InputError(detections.manifest + ": " + std::to_string(usable.size()) + " of " +
                     std::to_string(views.size()) + " views have enough corners for a pose (" +
                     std::to_string(kMinViewCorners) +
                     " or more, not on one line); a camera calibration needs at least 2, and 10 or "
                     "more cover a lens well");
  }

  // 1. The start: OpenCV's poses and principal point, or the caller's.
  Gauge gauge;
  gauge.level = m.levels.back();
  std::vector<model::ViewPose> start(views.size());
  LensShape shape;
  const auto t_init = Clock::now();
  if (options.start_poses) {
    if (options.start_poses->size() != views.size())
      throw InputError("start poses: one per view is needed");
    start = *options.start_poses;
    gauge.principal_point = options.start_principal_point.value_or(
        Eigen::Vector2d(0.5 * (m.width - 1), 0.5 * (m.height - 1)));
    m.summary.initialisation = "given";
  } else {
    say("initialising from OpenCV on " + std::to_string(usable.size()) + " views");
    std::vector<ViewCorners> corners;
    for (int v : usable) corners.push_back(views[static_cast<size_t>(v)].Used());
    const OpenCvStart s = StartFromOpenCv(corners, m.width, m.height, options.initialisation);
    for (size_t i = 0; i < usable.size(); ++i) start[static_cast<size_t>(usable[i])] = s.poses[i];
    gauge.principal_point = s.principal_point;
    m.summary.initialisation = s.model;
    m.summary.initial_rms = s.rms;
    out.notes.push_back(s.note);
    if (s.model == "opencv-fisheye-4") shape.core = CoreProjection::kEquidistant;
  }
  out.init_ms = MsSince(t_init);
  for (size_t v = 0; v < views.size(); ++v) views[v].pose = start[v];
  if (!options.core && shape.core == CoreProjection::kPinhole &&
      WidestRay(views) >= kPinholeStartAngle) {
    shape.core = CoreProjection::kEquidistant;
  }
  if (options.core) shape.core = *options.core;
  m.principal_point = gauge.principal_point;
  m.gauge_level = gauge.level;
  const int max_level_degree = std::min<int>(2, static_cast<int>(m.levels.size()) - 1);
  if (options.level_degree && *options.level_degree > max_level_degree) {
    throw InputError("level degree " + std::to_string(*options.level_degree) + " needs " +
                     std::to_string(*options.level_degree + 1) + " levels, the views have " +
                     std::to_string(m.levels.size()));
  }
  shape.degree = options.degree.value_or(shape.core == CoreProjection::kPinhole ? 5 : 7);
  shape.radial = std::max(shape.degree, options.radial_degree.value_or(shape.degree));
  shape.level_degree = std::min(options.level_degree.value_or(0), max_level_degree);
  if (options.degree && LensTerms(shape) * 4 > UsedPoints(views)) {
    throw InputError(
        "degree " + ShapeDegrees(shape) + " has " + std::to_string(LensTerms(shape)) +
        " terms per component; the " + std::to_string(UsedPoints(views)) +
        " corner observations support at most a quarter as many; lower it or add views");
  }
  const bool search =
      !options.degree || !options.core || (!options.level_degree && max_level_degree > 0);

  // 2.–4. Alternation; outliers; core and degrees by view (a full search, then one around its
  // choice at the poses that choice converges to); outliers again.
  LensFit fit;
  auto converge = [&] {
    say("alternating: " + ShapeLabel(shape));
    fit = Converge(&views, shape, &gauge, options, &out.rms_history);
  };
  auto exclude_outliers = [&](int rounds) {
    bool any = false;
    for (int round = 0; round < rounds && options.outlier_sigma > 0; ++round) {
      const std::vector<View> before = views;
      const size_t outliers_before = m.outliers.size(), notes_before = out.notes.size();
      const int found =
          MarkOutliers(&views, detections, FitLens(views, shape, gauge, options.q, true), options,
                       &m.outliers, &out.notes);
      if (found == 0) return any;
      if (found > kMaxOutlierFraction * UsedPoints(before)) {
        views = before;
        m.outliers.resize(outliers_before);
        out.notes.resize(notes_before);
        out.notes.push_back(std::to_string(found) + " corners lie beyond " +
                            Fixed(options.outlier_sigma, 1) +
                            " robust sigmas, too many to be outliers (over 5 %); none were "
                            "excluded: the lens model may not "
                            "suit these views");
        return any;
      }
      any = true;
      if (std::count_if(views.begin(), views.end(), [](const View& v) { return !v.excluded; }) <
          2) {
        throw InputError(detections.manifest +
                         ": fewer than 2 views are left after excluding outliers");
      }
      say(std::to_string(found) + " outlier" + (found > 1 ? "s" : "") + " excluded; re-converging");
      converge();
    }
    return any;
  };
  auto search_shape = [&](bool around) {
    say(around ? "checking the core and degree around the choice, at its poses"
               : "choosing the core and degree by cross-validation over views");
    const LensShape next =
        SearchShape(views, gauge, options, max_level_degree, shape,
                    around ? std::optional<LensShape>(shape) : std::nullopt, &out.trials);
    if (next == shape) return false;
    shape = next;
    converge();
    return true;
  };
  // The full search at the start's poses (OpenCV's are close to the truth; an unsuitable first
  // model would bend them), then converge, then look around the choice at its own poses.
  if (search) {
    say("choosing the core and degree by cross-validation over views, at the start's poses");
    shape = SearchShape(views, gauge, options, max_level_degree, shape, std::nullopt, &out.trials);
  }
  converge();
  exclude_outliers(3);
  if (search && search_shape(true)) exclude_outliers(2);
  m.core = shape.core;
  m.principal_point =
      gauge.principal_point;  // where the lens's axis meets the image, with radial terms
  out.degree = shape.degree;
  out.radial = shape.radial;
  out.level_degree = shape.level_degree;
  out.terms = LensTerms(shape);
  // Every trial once, at its latest poses, in order of core, level degree, degree and radial
  // degree.
  {
    std::map<std::tuple<int, int, int, int>, CameraDegreeTrial> latest;
    for (const CameraDegreeTrial& t : out.trials)
      latest[{static_cast<int>(t.core), t.level_degree, t.degree, t.radial}] = t;
    out.trials.clear();
    for (const auto& [key, t] : latest) out.trials.push_back(t);
  }
  fit = FitLens(views, shape, gauge, options.q, true);
  const double view_cv = ViewCrossValidation(views, fit, options.q);
  for (size_t r = 0; r < fit.rows.size(); ++r) {
    const auto [vi, k] = fit.rows[r];
    out.residuals.push_back({vi, views[static_cast<size_t>(vi)].obs[static_cast<size_t>(k)].pixel,
                             fit.fit.residuals.row(static_cast<Eigen::Index>(r)).transpose()});
  }

  // 5. The inverse, and the model.
  say("fitting the inverse");
  const ScatteredFit inverse = FitInverse(fit, 12, &out.inverse_degree);
  const std::vector<int> forward_degrees = {shape.radial, shape.radial, shape.level_degree};
  const std::vector<int> inverse_degrees = {out.inverse_degree, out.inverse_degree,
                                            shape.level_degree};
  m.forward = {Component(fit.fit.map, 0, "pixel_x", "px", {"u1", "u2", "level"}, forward_degrees,
                         shape.radial),
               Component(fit.fit.map, 1, "pixel_y", "px", {"u1", "u2", "level"}, forward_degrees,
                         shape.radial)};
  m.lens_degree = shape.degree;
  m.lens_radial_degree = shape.radial;
  m.inverse = {Component(inverse.map, 0, "u1", "1", {"pixel_x", "pixel_y", "level"},
                         inverse_degrees, out.inverse_degree),
               Component(inverse.map, 1, "u2", "1", {"pixel_x", "pixel_y", "level"},
                         inverse_degrees, out.inverse_degree)};
  const int n = static_cast<int>(fit.rows.size());
  const int used_views = static_cast<int>(
      std::count_if(views.begin(), views.end(), [](const View& v) { return !v.excluded; }));
  // Free parameters: both components' terms less the three gauge constraints, and 6 per view.
  const double dof = 2.0 * n - (2.0 * LensTerms(shape) - 3.0) - 6.0 * used_views;
  for (int c = 0; c < 2; ++c) {
    model::ComponentStats& s = m.forward[static_cast<size_t>(c)].stats;
    s.observations = n;
    s.rms = std::sqrt(fit.fit.residuals.col(c).squaredNorm() / n);
    s.max = fit.fit.residuals.col(c).cwiseAbs().maxCoeff();
    s.loo_rms = view_cv / std::sqrt(2.0);  // the view cross-validation, per component
    s.loo_max = std::numeric_limits<double>::quiet_NaN();  // not computed: null in calib.json
    if (dof > 0) s.noise_sigma = std::sqrt(fit.fit.residuals.squaredNorm() / dof);
    s.outliers_excluded = static_cast<int>(
        std::count_if(m.outliers.begin(), m.outliers.end(), [&](const model::Outlier& o) {
          return o.component == m.forward[static_cast<size_t>(c)].name;
        }));
    m.forward[static_cast<size_t>(c)].loo_rms = s.loo_rms;
    model::ComponentStats& si = m.inverse[static_cast<size_t>(c)].stats;
    si.observations = n;
    si.rms = std::sqrt(inverse.residuals.col(c).squaredNorm() / n);
    si.max = inverse.residuals.col(c).cwiseAbs().maxCoeff();
    si.loo_rms = si.loo_max =
        std::numeric_limits<double>::quiet_NaN();  // the inverse is not cross-validated
  }
  // Views: poses, residuals and hulls; an excluded view's pose at the final model, for its RMS.
  const std::map<int, double> view_rms = ViewRms(fit);
  const Lens lens = fit.lens();
  for (size_t vi = 0; vi < views.size(); ++vi) {
    View& v = views[vi];
    model::CameraView cv_out;
    cv_out.id = v.id;
    cv_out.images = v.images;
    cv_out.excluded = v.excluded;
    cv_out.note = v.note;
    if (v.excluded && static_cast<int>(v.obs.size()) >= kMinViewCorners && SpansThePlane(v) &&
        !(v.pose.translation.z() == 0)) {
      View all = v;
      for (Observation& o : all.obs) o.used = true;
      const ViewCorners corners = all.Used();
      v.pose = SolvePose(lens, corners, v.pose);
      std::vector<double> r(2 * static_cast<size_t>(corners.size()));
      double pose[6];
      PoseArray(v.pose, pose);
      ViewResiduals(lens, corners, pose, r.data(), nullptr, nullptr);
      cv_out.rms = std::sqrt(
          Eigen::Map<Eigen::VectorXd>(r.data(), static_cast<Eigen::Index>(r.size())).squaredNorm() /
          corners.size());
    }
    cv_out.camera_from_board = v.pose;
    if (!v.excluded) {
      cv_out.corners = v.used_count();
      cv_out.rms = view_rms.count(static_cast<int>(vi)) ? view_rms.at(static_cast<int>(vi)) : 0.0;
      std::vector<Eigen::Vector2d> pixels;
      for (const Observation& o : v.obs) {
        if (o.used) pixels.push_back(o.pixel);
      }
      cv_out.hull = model::ConvexHull(pixels);
    }
    m.views.push_back(cv_out);
  }
  if (dof > 0) {
    say("predicting the projection uncertainty");
    out.uncertainty = UncertaintyOf(views, fit, gauge, options.q,
                                    std::sqrt(fit.fit.residuals.squaredNorm() / dof));
  }
  model::CameraSummary& s = m.summary;
  s.iterations = static_cast<int>(out.rms_history.size()) - 1;
  s.rms = fit.rms;
  if (dof > 0) s.noise_sigma = std::sqrt(fit.fit.residuals.squaredNorm() / dof);
  s.view_cv_rms = view_cv;
  s.observations = n;
  std::set<std::pair<int, int>> corners;
  for (const auto& [vi, k] : fit.rows)
    corners.insert({vi, views[static_cast<size_t>(vi)].obs[static_cast<size_t>(k)].key});
  s.corners = static_cast<int>(corners.size());
  SummariseFrame(&m);
  if (out.uncertainty) SummariseUncertainty(*out.uncertainty, &m, &out.uncertainty_grid);
  out.fit_ms = MsSince(t_start);

  // The cross-check: every pose and coefficient at once, from the start, under the same gauge.
  if (options.crosscheck) {
    say("cross-checking with a joint Ceres refinement");
    const auto t0 = Clock::now();
    std::vector<View> joint_views = views;
    for (size_t v = 0; v < views.size(); ++v) joint_views[v].pose = start[v];
    const LensFit first = FitLens(joint_views, shape, gauge, options.q, false);
    // The gauge in the first fit's monomials: e(t0)ᵀa = value, ∂e/∂u1(t0)ᵀa = 0.
    const PolynomialMap& shape_map = first.fit.map;
    const int mt = shape_map.exponents().size();
    const double t0v[3] = {shape_map.scaling().ToUnit(0, 0.0), shape_map.scaling().ToUnit(1, 0.0),
                           shape_map.scaling().ToUnit(2, gauge.level)};
    Eigen::VectorXd e0(mt), e1(mt);
    EvaluateMonomialDerivative(shape_map.exponents(), t0v, {0, 0, 0}, e0.data());
    EvaluateMonomialDerivative(shape_map.exponents(), t0v, {1, 0, 0}, e1.data());
    const bool radial = shape.radial > shape.degree;
    const Eigen::MatrixXd radial_x =
        radial ? RadialConstraints(shape_map.exponents(), shape, 0) : Eigen::MatrixXd(0, mt);
    const Eigen::MatrixXd radial_y =
        radial ? RadialConstraints(shape_map.exponents(), shape, 1) : Eigen::MatrixXd(0, mt);
    std::vector<Eigen::MatrixXd> rows = {Eigen::MatrixXd(1 + radial_x.rows(), mt),
                                         Eigen::MatrixXd(2 + radial_y.rows(), mt)};
    rows[0].row(0) = e0.transpose();
    rows[0].bottomRows(radial_x.rows()) = radial_x;
    rows[1].row(0) = e0.transpose();
    rows[1].row(1) = e1.transpose() / shape_map.scaling().half_range()[0];
    rows[1].bottomRows(radial_y.rows()) = radial_y;
    const std::vector<Eigen::VectorXd> values = {
        Eigen::VectorXd::Constant(1, gauge.principal_point.x()),
        Eigen::Vector2d(gauge.principal_point.y(), 0.0)};
    std::vector<ViewCorners> corners_used;
    std::vector<model::ViewPose> poses_used;
    for (const View& v : joint_views) {
      if (v.excluded) continue;
      corners_used.push_back(v.Used());
      poses_used.push_back(v.pose);
    }
    const JointRefinement joint =
        RefineJointly(shape.core, shape_map, rows, values, corners_used, poses_used);
    const PolynomialMap joint_map(shape_map.exponents(), shape_map.scaling(), joint.coefficients);
    model::CameraModel jm = m;
    jm.forward = {Component(joint_map, 0, "pixel_x", "px", {"u1", "u2", "level"}, forward_degrees,
                            shape.radial),
                  Component(joint_map, 1, "pixel_y", "px", {"u1", "u2", "level"}, forward_degrees,
                            shape.radial)};
    double sum2 = 0;
    int count = 0;
    const Lens joint_lens = Lens::Of(shape.core, joint_map);
    for (size_t v = 0, used_index = 0; v < joint_views.size(); ++v) {
      if (joint_views[v].excluded) continue;
      const model::ViewPose& pose = joint.poses[used_index];
      jm.views[v].camera_from_board = pose;
      double p[6];
      PoseArray(pose, p);
      std::vector<double> r(2 * static_cast<size_t>(corners_used[used_index].size()));
      ViewResiduals(joint_lens, corners_used[used_index], p, r.data(), nullptr, nullptr);
      double view2 = 0;
      for (double e : r) view2 += e * e;
      jm.views[v].rms = std::sqrt(view2 / std::max(1, corners_used[used_index].size()));
      sum2 += view2;
      count += corners_used[used_index].size();
      ++used_index;
    }
    jm.summary.rms = count ? std::sqrt(sum2 / count) : 0.0;
    jm.summary.initialisation += " (joint Ceres refinement)";
    out.joint = std::move(jm);
    const auto [rms, worst] = ProjectionDifference(m, joint_map, m.DefaultLevel());
    s.crosscheck_rms = rms;
    s.crosscheck_max = worst;
    out.crosscheck_ms = MsSince(t0);
    out.notes.push_back("joint Ceres refinement: " + std::to_string(joint.iterations) +
                        " iterations" +
                        (joint.converged ? "" : " (it did not report convergence)"));
  }
  return out;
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

model::ViewPose FitPose(const model::CameraModel& m, const std::vector<Eigen::Vector3d>& board,
                        const std::vector<Eigen::Vector2d>& pixel,
                        const std::vector<double>& level) {
  if (board.size() < 4 || board.size() != pixel.size() || level.size() != pixel.size()) {
    throw InputError("a pose needs at least 4 corners, each with its board point, pixel and level");
  }
  if (m.forward.size() != 2) throw InputError("the camera model has no forward map");
  // A start: PnP on the rays in front of the camera, as normalised pinhole points.
  std::vector<cv::Point3d> object;
  std::vector<cv::Point2d> image;
  for (size_t i = 0; i < pixel.size(); ++i) {
    const auto ray = m.Unproject(pixel[i], level[i]);
    if (!ray || ray->z() < 0.2) continue;
    object.emplace_back(board[i].x(), board[i].y(), board[i].z());
    image.emplace_back(ray->x() / ray->z(), ray->y() / ray->z());
  }
  if (object.size() < 4)
    throw InputError("fewer than 4 corners unproject in front of the camera; no pose start");
  cv::Mat rvec, tvec;
  bool planar = true;
  for (const cv::Point3d& p : object) planar = planar && p.z == 0;
  try {
    cv::solvePnP(object, image, cv::Mat::eye(3, 3, CV_64F), cv::Mat(), rvec, tvec, false,
                 planar ? cv::SOLVEPNP_IPPE : cv::SOLVEPNP_ITERATIVE);
  } catch (const cv::Exception& e) {
    throw InputError("no pose start (cv::solvePnP: " + e.err + ")");
  }
  model::ViewPose start;
  start.rotation = Eigen::Vector3d(rvec.at<double>(0), rvec.at<double>(1), rvec.at<double>(2));
  start.translation = Eigen::Vector3d(tvec.at<double>(0), tvec.at<double>(1), tvec.at<double>(2));
  const PolynomialMap lens = LensMapOf(m);
  ViewCorners corners;
  corners.board = board;
  corners.pixel = pixel;
  corners.level = level;
  return SolvePose(Lens::Of(m.core, lens), corners, start);
}

}  // namespace orthocal::camera
