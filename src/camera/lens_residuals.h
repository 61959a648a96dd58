#pragma once
// The camera model's residuals and their Jacobians, shared by the per-view pose solves, the
// joint refinement (both Ceres) and the closed-form cross-validation by view. Private to the
// camera module.

#include <cmath>
#include <vector>

#include <Eigen/Core>

#include "orthocal/core/axis_scaling.h"
#include "orthocal/core/exponent_set.h"
#include "orthocal/core/polynomial_map.h"
#include "orthocal/model/camera_model.h"

namespace orthocal::camera {

// One view's corners.
struct ViewCorners {
  std::vector<Eigen::Vector3d> board;
  std::vector<double> level;
  std::vector<Eigen::Vector2d> pixel;
  int size() const { return static_cast<int>(pixel.size()); }
};

// The rows of a view's distinct board points (the first observation of each), evenly thinned
// to at most `most`: what the starts work on.
std::vector<int> ThinnedRows(const ViewCorners& view, int most);

// P as raw coefficients: pixel_x = Σ ax_i e_i(t), pixel_y = Σ ay_i e_i(t), t = scaling(u1, u2,
// level).
struct Lens {
  model::CoreProjection core = model::CoreProjection::kPinhole;
  const ExponentSet* exponents = nullptr;
  const AxisScaling* scaling = nullptr;
  const double* ax = nullptr;
  const double* ay = nullptr;

  static Lens Of(model::CoreProjection core, const PolynomialMap& map) {
    return {core, &map.exponents(), &map.scaling(), map.coefficients().col(0).data(),
            map.coefficients().col(1).data()};
  }
  int scratch_size() const;
  // pixel, ∂pixel/∂u (row-major 2 × 2) and, when e is not null, the monomials e(t) (size()).
  void Evaluate(double u1, double u2, double level, double* pixel, double* jacobian, double* e,
                double* scratch) const;
};

// The lens of a camera model's two forward components as one two-output map (for Lens::Of).
PolynomialMap LensMapOf(const model::CameraModel& m);

// Whether every residual is finite (a cost function's answer to Ceres: false where a corner
// leaves the core).
inline bool AllFinite(const double* values, int n) {
  for (int i = 0; i < n; ++i) {
    if (!std::isfinite(values[i])) return false;
  }
  return true;
}

// A pose as the 6 parameters the solvers use, (angle-axis, translation), and back.
void PoseArray(const model::ViewPose& p, double* out);
model::ViewPose PoseOf(const double* in);

// r_i = P(core(R b_i + t), L_i) − z_i, two rows per corner, for pose = (angle-axis, translation);
// with `jacobian` (2N × 6, row-major) ∂r/∂pose; with `monomials` (N × m, row-major) e(t(u_i)).
void ViewResiduals(const Lens& lens, const ViewCorners& view, const double* pose, double* residuals,
                   double* jacobian, double* monomials);

// ∂r/∂a_axis for the residuals above, from their monomials (N × m, row-major): row 2i + axis is
// e(t_i), the other rows zero (2N × m, row-major).
void CoefficientJacobian(const std::vector<double>& monomials, int n, int m, int axis,
                         double* jacobian);

// Poses given P: Levenberg–Marquardt (Ceres, dense QR) on one view's corners from `start`.
model::ViewPose SolvePose(const Lens& lens, const ViewCorners& view, const model::ViewPose& start);

struct JointRefinement {
  std::vector<model::ViewPose> poses;
  Eigen::MatrixXd coefficients;  // terms × 2, in the lens's exponents and scaling
  int iterations = 0;
  bool converged = false;
};

// Every pose and every coefficient at once (Ceres, Schur complement on the poses), from the given
// start, keeping A_k a_k = d_k for each pixel component k (an affine-subspace manifold): the
// cross-check of the alternation.
JointRefinement RefineJointly(model::CoreProjection core, const PolynomialMap& start_lens,
                              const std::vector<Eigen::MatrixXd>& constraint_rows,
                              const std::vector<Eigen::VectorXd>& constraint_values,
                              const std::vector<ViewCorners>& views,
                              const std::vector<model::ViewPose>& start_poses);

}  // namespace orthocal::camera
