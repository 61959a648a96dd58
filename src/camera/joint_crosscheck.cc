#include "joint_crosscheck.h"

#include <algorithm>
#include <cmath>
#include <utility>
#include <vector>

#include "orthocal/core/monomials.h"

namespace orthocal::camera {
namespace {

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

}  // namespace

std::vector<Eigen::MatrixXd> GaugeRows(const PolynomialMap& shape_map, const LensShape& shape,
                                       const Gauge& gauge, bool with_principal_point) {
  // The gauge in the map's monomials: e(t0)ᵀa = value, ∂e/∂u1(t0)ᵀa = 0.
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
  const int pp = with_principal_point ? 1 : 0;
  std::vector<Eigen::MatrixXd> rows = {Eigen::MatrixXd(pp + radial_x.rows(), mt),
                                       Eigen::MatrixXd(pp + 1 + radial_y.rows(), mt)};
  if (pp) rows[0].row(0) = e0.transpose();
  rows[0].bottomRows(radial_x.rows()) = radial_x;
  if (pp) rows[1].row(0) = e0.transpose();
  rows[1].row(pp) = e1.transpose() / shape_map.scaling().half_range()[0];
  rows[1].bottomRows(radial_y.rows()) = radial_y;
  return rows;
}

JointCrossCheck CrossCheckJointly(const std::vector<BoardView>& views,
                                  const std::vector<model::ViewPose>& start, const LensShape& shape,
                                  const Gauge& gauge, double q,
                                  const model::CameraModel& alternated) {
  std::vector<BoardView> joint_views = views;
  for (size_t v = 0; v < views.size(); ++v) joint_views[v].pose = start[v];
  const LensFit first = FitLens(joint_views, shape, gauge, q, false);
  const PolynomialMap& shape_map = first.fit.map;
  const std::vector<Eigen::MatrixXd> rows = GaugeRows(shape_map, shape, gauge);
  const std::vector<Eigen::VectorXd> values = {
      Eigen::VectorXd::Constant(1, gauge.principal_point.x()),
      Eigen::Vector2d(gauge.principal_point.y(), 0.0)};
  std::vector<ViewCorners> corners_used;
  std::vector<model::ViewPose> poses_used;
  for (const BoardView& v : joint_views) {
    if (v.excluded) continue;
    corners_used.push_back(v.Used());
    poses_used.push_back(v.pose);
  }
  const JointRefinement joint =
      RefineJointly(shape.core, shape_map, rows, values, corners_used, poses_used);
  const PolynomialMap joint_map(shape_map.exponents(), shape_map.scaling(), joint.coefficients);
  JointCrossCheck out;
  model::CameraModel& jm = out.model;
  jm = alternated;
  jm.forward = ForwardComponents(joint_map, shape);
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
  const auto [rms, worst] = ProjectionDifference(alternated, joint_map, alternated.DefaultLevel());
  out.rms = rms;
  out.max = worst;
  out.note = "joint Ceres refinement: " + std::to_string(joint.iterations) + " iterations" +
             (joint.converged ? "" : " (it did not report convergence)");
  return out;
}

}  // namespace orthocal::camera
