#include "lens_residuals.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <memory>
#include <set>
#include <vector>

#include <Eigen/QR>
#include <ceres/ceres.h>
#include <ceres/rotation.h>

#include "affine_subspace.h"
#include "crosscheck/solver_options.h"
#include "orthocal/core/monomials.h"

namespace orthocal::camera {

PolynomialMap LensMapOf(const model::CameraModel& m) {
  const PolynomialMap& px = m.forward[0].map;
  Eigen::MatrixXd a(px.exponents().size(), 2);
  a.col(0) = px.coefficients().col(0);
  a.col(1) = m.forward[1].map.coefficients().col(0);
  return PolynomialMap(px.exponents(), px.scaling(), a);
}

std::vector<int> ThinnedRows(const ViewCorners& view, int most) {
  std::vector<int> rows;
  std::set<std::array<double, 3>> seen;
  for (int i = 0; i < view.size(); ++i) {
    const Eigen::Vector3d& b = view.board[static_cast<size_t>(i)];
    if (seen.insert({b.x(), b.y(), b.z()}).second) rows.push_back(i);
  }
  const double step = std::max(1.0, static_cast<double>(rows.size()) / most);
  std::vector<int> out;
  for (double k = 0; k < static_cast<double>(rows.size()); k += step)
    out.push_back(rows[static_cast<size_t>(k)]);
  return out;
}

namespace {

using RowMajor = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
using Jet6 = ceres::Jet<double, 6>;

// p = R(r) b + t and ∂p/∂(r, t) (3 × 6, row-major).
void TransformWithJacobian(const double* pose, const Eigen::Vector3d& board, double* p,
                           double* dp) {
  Jet6 r[3], b[3], q[3];
  for (int k = 0; k < 3; ++k) {
    r[k] = Jet6(pose[k], k);
    b[k] = Jet6(board[k]);
  }
  ceres::AngleAxisRotatePoint(r, b, q);
  for (int k = 0; k < 3; ++k) {
    q[k] += Jet6(pose[3 + k], 3 + k);
    p[k] = q[k].a;
    for (int j = 0; j < 6; ++j) dp[k * 6 + j] = q[k].v[j];
  }
}

void Transform(const double* pose, const Eigen::Vector3d& board, double* p) {
  ceres::AngleAxisRotatePoint(pose, board.data(), p);
  for (int k = 0; k < 3; ++k) p[k] += pose[3 + k];
}

class ViewCost final : public ceres::CostFunction {
 public:
  ViewCost(const Lens& lens, const ViewCorners& view) : lens_(lens), view_(view) {
    set_num_residuals(2 * view.size());
    mutable_parameter_block_sizes()->push_back(6);
  }
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override {
    ViewResiduals(lens_, view_, parameters[0], residuals, jacobians ? jacobians[0] : nullptr,
                  nullptr);
    return AllFinite(residuals, num_residuals());
  }

 private:
  const Lens& lens_;
  const ViewCorners& view_;
};

// Pose (6), ax (m), ay (m) → the view's 2N residuals.
class JointCost final : public ceres::CostFunction {
 public:
  JointCost(model::CoreProjection core, const PolynomialMap& shape, const ViewCorners& view)
      : core_(core), shape_(shape), view_(view) {
    set_num_residuals(2 * view.size());
    mutable_parameter_block_sizes()->push_back(6);
    mutable_parameter_block_sizes()->push_back(shape.exponents().size());
    mutable_parameter_block_sizes()->push_back(shape.exponents().size());
  }
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override {
    const Lens lens{core_, &shape_.exponents(), &shape_.scaling(), parameters[1], parameters[2]};
    const int n = view_.size();
    const int m = shape_.exponents().size();
    const bool want = jacobians != nullptr;
    std::vector<double> monomials(want ? static_cast<size_t>(n) * m : 0);
    ViewResiduals(lens, view_, parameters[0], residuals, want ? jacobians[0] : nullptr,
                  want ? monomials.data() : nullptr);
    if (!AllFinite(residuals, 2 * n)) return false;
    if (!want) return true;
    for (int axis = 0; axis < 2; ++axis) {
      if (jacobians[1 + axis]) CoefficientJacobian(monomials, n, m, axis, jacobians[1 + axis]);
    }
    return true;
  }

 private:
  model::CoreProjection core_;
  const PolynomialMap& shape_;
  const ViewCorners& view_;
};

}  // namespace

void CoefficientJacobian(const std::vector<double>& monomials, int n, int m, int axis,
                         double* jacobian) {
  Eigen::Map<RowMajor> j(jacobian, 2 * n, m);
  j.setZero();
  for (int i = 0; i < n; ++i) {
    j.row(2 * i + axis) =
        Eigen::Map<const Eigen::RowVectorXd>(&monomials[static_cast<size_t>(i) * m], m);
  }
}

void PoseArray(const model::ViewPose& p, double* out) {
  for (int k = 0; k < 3; ++k) {
    out[k] = p.rotation[k];
    out[3 + k] = p.translation[k];
  }
}

model::ViewPose PoseOf(const double* in) {
  model::ViewPose p;
  p.rotation = Eigen::Vector3d(in[0], in[1], in[2]);
  p.translation = Eigen::Vector3d(in[3], in[4], in[5]);
  return p;
}

int Lens::scratch_size() const {
  return 2 * MonomialScratchSize(*exponents) + 4 * exponents->size() + 3;
}

void Lens::Evaluate(double u1, double u2, double level, double* pixel, double* jacobian,
                    double* e_out, double* scratch) const {
  const int m = exponents->size();
  const double t[3] = {scaling->ToUnit(0, u1), scaling->ToUnit(1, u2), scaling->ToUnit(2, level)};
  double* powers = scratch;
  double* e = powers + 2 * MonomialScratchSize(*exponents);
  double* de = e + m;  // 3 × m
  EvaluateMonomialsWithGradient(*exponents, t, powers, e, de);
  double x = 0, y = 0, x1 = 0, x2 = 0, y1 = 0, y2 = 0;
  for (int i = 0; i < m; ++i) {
    x += ax[i] * e[i];
    y += ay[i] * e[i];
    x1 += ax[i] * de[i];
    x2 += ax[i] * de[m + i];
    y1 += ay[i] * de[i];
    y2 += ay[i] * de[m + i];
  }
  pixel[0] = x;
  pixel[1] = y;
  if (jacobian) {
    const double h1 = scaling->half_range()[0], h2 = scaling->half_range()[1];
    jacobian[0] = x1 / h1;
    jacobian[1] = x2 / h2;
    jacobian[2] = y1 / h1;
    jacobian[3] = y2 / h2;
  }
  if (e_out) {
    for (int i = 0; i < m; ++i) e_out[i] = e[i];
  }
}

void ViewResiduals(const Lens& lens, const ViewCorners& view, const double* pose, double* residuals,
                   double* jacobian, double* monomials) {
  std::vector<double> scratch(static_cast<size_t>(lens.scratch_size()));
  const int m = lens.exponents->size();
  for (int i = 0; i < view.size(); ++i) {
    double p[3], dp[18];
    if (jacobian) {
      TransformWithJacobian(pose, view.board[static_cast<size_t>(i)], p, dp);
    } else {
      Transform(pose, view.board[static_cast<size_t>(i)], p);
    }
    Eigen::Matrix<double, 2, 3> du;
    const Eigen::Vector2d u = model::CoreFromPoint(lens.core, Eigen::Vector3d(p[0], p[1], p[2]),
                                                   jacobian ? &du : nullptr);
    double pixel[2], dpdu[4];
    lens.Evaluate(u.x(), u.y(), view.level[static_cast<size_t>(i)], pixel,
                  jacobian ? dpdu : nullptr,
                  monomials ? monomials + static_cast<size_t>(i) * m : nullptr, scratch.data());
    residuals[2 * i] = pixel[0] - view.pixel[static_cast<size_t>(i)].x();
    residuals[2 * i + 1] = pixel[1] - view.pixel[static_cast<size_t>(i)].y();
    if (jacobian) {
      const Eigen::Map<const Eigen::Matrix<double, 2, 2, Eigen::RowMajor>> dP(dpdu);
      const Eigen::Map<const Eigen::Matrix<double, 3, 6, Eigen::RowMajor>> dT(dp);
      Eigen::Map<Eigen::Matrix<double, 2, 6, Eigen::RowMajor>>(jacobian + 12 * i) = dP * du * dT;
    }
  }
}

model::ViewPose SolvePose(const Lens& lens, const ViewCorners& view, const model::ViewPose& start) {
  double pose[6];
  PoseArray(start, pose);
  ceres::Problem::Options problem_options;
  problem_options.cost_function_ownership = ceres::TAKE_OWNERSHIP;
  ceres::Problem problem(problem_options);
  problem.AddResidualBlock(new ViewCost(lens, view), nullptr, pose);
  const ceres::Solver::Options options = QuietSolverOptions(ceres::DENSE_QR, 100, 1e-16, 1e-14);
  ceres::Solver::Summary summary;
  ceres::Solve(options, &problem, &summary);
  return PoseOf(pose);
}

JointRefinement RefineJointly(model::CoreProjection core, const PolynomialMap& start_lens,
                              const std::vector<Eigen::MatrixXd>& constraint_rows,
                              const std::vector<Eigen::VectorXd>& constraint_values,
                              const std::vector<ViewCorners>& views,
                              const std::vector<model::ViewPose>& start_poses) {
  (void)constraint_values;  // the start satisfies them; the manifold keeps them
  const int m = start_lens.exponents().size();
  std::vector<double> poses(6 * views.size());
  for (size_t v = 0; v < views.size(); ++v) PoseArray(start_poses[v], &poses[6 * v]);
  // P's two components in one buffer, pixel_x's first: Ceres orders the parameter blocks of an
  // elimination group by their addresses, so two separate allocations would make the solve's
  // order of operations, and its last bits, depend on where the heap put them.
  Eigen::MatrixXd coefficients = start_lens.coefficients();  // terms × 2, column-major
  double* ax = coefficients.col(0).data();
  double* ay = coefficients.col(1).data();
  ceres::Problem::Options problem_options;
  problem_options.cost_function_ownership = ceres::TAKE_OWNERSHIP;
  problem_options.manifold_ownership = ceres::TAKE_OWNERSHIP;
  ceres::Problem problem(problem_options);
  for (size_t v = 0; v < views.size(); ++v) {
    problem.AddResidualBlock(new JointCost(core, start_lens, views[v]), nullptr, &poses[6 * v], ax,
                             ay);
  }
  problem.SetManifold(ax, new AffineSubspace(constraint_rows.size() > 0 ? constraint_rows[0]
                                                                        : Eigen::MatrixXd(0, m)));
  problem.SetManifold(ay, new AffineSubspace(constraint_rows.size() > 1 ? constraint_rows[1]
                                                                        : Eigen::MatrixXd(0, m)));
  auto* ordering = new ceres::ParameterBlockOrdering;
  for (size_t v = 0; v < views.size(); ++v) ordering->AddElementToGroup(&poses[6 * v], 0);
  ordering->AddElementToGroup(ax, 1);
  ordering->AddElementToGroup(ay, 1);
  ceres::Solver::Options options = QuietSolverOptions(ceres::DENSE_SCHUR, 500, 1e-16, 1e-14);
  options.linear_solver_ordering.reset(ordering);
  ceres::Solver::Summary summary;
  ceres::Solve(options, &problem, &summary);
  JointRefinement out;
  for (size_t v = 0; v < views.size(); ++v) out.poses.push_back(PoseOf(&poses[6 * v]));
  out.coefficients = coefficients;
  out.iterations = static_cast<int>(summary.iterations.size());
  out.converged = summary.termination_type == ceres::CONVERGENCE;
  return out;
}

}  // namespace orthocal::camera
