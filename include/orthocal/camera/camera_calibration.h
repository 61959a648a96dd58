#pragma once
// Calibrating a camera from many views of a board: the camera model of model/camera_model.h,
// with Sizov's estimator at its centre.
//
//   p = R_v b + t_v  (view v's pose)  →  u = core(p)  →  pixel = P(u, level)
//
// Estimation, CalibrateCamera's stages in order (each in its own file of src/camera, with the
// problem's types in lens_problem.h, and tested alone in tests/camera/camera_stages_test.cc):
//  1. The start (camera_start.cc): the views screened for a pose each, then orthocal's own
//     radial start (radial_start.h: radial alignment per view, the radial profile and depths in
//     closed form, a generic radial model refined with the poses; any lens to past 180°), or
//     OpenCV's calibrateCamera with the rational model or cv::fisheye when asked (or when the
//     own start fails; opencv_initialisation.cc). Only its poses and principal point are used.
//  2. The alternation (alternation.cc), until the RMS changes by less than `tolerance_px`:
//      * P given the poses: closed form, in the basis orthonormal on the observed u points
//        (FitScattered: (17) on the marginals, one Cholesky step, (13)/(14) in batch), with the
//        gauge constraints as an orthogonal projection of the estimate (lens_problem.cc);
//      * the poses given P: one small Ceres problem per view (6 parameters), views in parallel
//        (lens_residuals.cc);
//      * then a coupled correction of all poses together, which plain alternation is slow to
//        find (the views' poses all trade against P's low terms): a Gauss–Newton step on the
//        poses with P eliminated in closed form. Its normal-equation block for P is (q + n)·I in
//        the orthonormal basis, so the elimination is one product with the basis values and a
//        6V × 6V solve; the step is kept only when it lowers the RMS (Levenberg–Marquardt
//        damping otherwise). It takes the alternation from linear to quadratic convergence.
//  3. Core and degrees by cross-validation by view (shape_search.cc): for each candidate (core
//     projection, total degree over u, radial degree, degree in level), every view is left out
//     in closed form ((I − H_GG)⁻¹ e_G, the constrained hat matrix of its corners), its pose
//     refitted to the left-out prediction from half of its corners (linearised) and scored on
//     the other half, and the other way round; the poses are those of the converged fit (they are
//     physical, not the model's). The fewest terms within 0.25 % of the best error win
//     (core/model_selection.h), and the fit is re-converged at that choice; a second search
//     around it, at its own poses, follows the outliers. The pinhole core is a candidate while
//     every ray is within 75° of the axis.
//  4. Outliers (lens_outliers.cc): single corners whose studentised residual exceeds
//     `outlier_sigma` robust sigmas, and whole views only when most of their corners do, are
//     reported and excluded, corners that fit again restored, and the fit re-converged (three
//     rounds at most, two after the second search); a round that would exclude over 5 % of the
//     corners or an eighth of the views is taken back.
//  5. The inverse Q (lens_inverse.cc): (pixel, level) → u on the forward estimates at the
//     observed points and a grid over the views' hulls (conclusion 3), the lowest degree whose
//     round trip is within 0.01 px, or the best up to 12.
//  6. The projection uncertainty (lens_uncertainty.cc), and the summary over the frame.
//  7. The cross-check, when asked (joint_crosscheck.cc).
//
// Gauge (model/camera_model.h): P(0, gauge_level) = the principal point, and ∂pixel_y/∂u1 = 0
// there. These three linear constraints fix the rotation of the camera frame that the poses
// could otherwise trade against P's low terms. The principal point is OpenCV's when P has no
// radial terms, and estimated with the poses (in the coupled step) when it has: radial terms
// single out the lens's axis.
//
// Cross-check (optional): a joint Ceres refinement of every pose and every coefficient, from
// the same start (the OpenCV poses and the first P), under the same gauge (an affine-subspace
// manifold on the coefficients), compared with the alternation over the covered frame.

#include <functional>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "orthocal/core/orthonormal_basis.h"
#include "orthocal/detect/manifest_detection.h"
#include "orthocal/model/camera_model.h"

namespace orthocal::camera {

// The start: orthocal's own radial start (kAuto, camera/radial_start.h: no OpenCV), or OpenCV's
// (kOpenCv: the rational model, and cv::fisheye too when that is poor or the views are wide;
// kRational, kFisheye: that model alone).
enum class Initialisation { kAuto, kOpenCv, kRational, kFisheye };

// "auto" (or "radial"), "opencv", "rational", "fisheye" → the enum; throws InputError naming
// `field` otherwise.
Initialisation ParseInitialisation(const std::string& text, const std::string& field);

struct CameraCalibrationOptions {
  Initialisation initialisation = Initialisation::kAuto;
  // The core projection; nullopt: by view cross-validation.
  std::optional<model::CoreProjection> core;
  // Total degree of P over (u1, u2), the degree its radial terms reach beyond that, and its
  // degree in level; nullopt: by view cross-validation.
  std::optional<int> degree;
  std::optional<int> radial_degree;
  std::optional<int> level_degree;
  int max_degree = 12;
  double q = 0;
  double outlier_sigma = 6;  // corners; 0 keeps every corner and view
  double tolerance_px = 1e-6;
  int max_iterations = 50;  // turns of the alternation at one shape; a note says when reached
  bool crosscheck = false;
  // A start of one's own instead of OpenCV's (tests of the gauge): one pose per view of
  // CameraViews(), and the principal point of the gauge.
  std::optional<std::vector<model::ViewPose>> start_poses;
  std::optional<Eigen::Vector2d> start_principal_point;
};

// One degree choice the search evaluated.
struct CameraDegreeTrial {
  model::CoreProjection core = model::CoreProjection::kPinhole;
  int degree = 0, radial = 0, level_degree = 0, terms = 0;
  double cv_rms = 0;  // held-out views, px
};

// The predicted projection uncertainty, to first order: the covariance of the pixel that a point
// fixed in the world projects to, from the corners' noise (σ̂, the residuals over their degrees
// of freedom) through the joint estimate of P and every view's pose (and the lens's axis). With
// the poses fixed it would be σ̂² φ(u)ᵀφ(u) / n per component, φ the basis orthonormal on the
// observed u; the poses add M Cov(poses) Mᵀ, M being how P's coefficients follow the poses (the
// coupled step's elimination). That is the covariance in the gauge's frame, which pins the axis
// at the principal point: there the camera frame's own rotation shows as P bending everywhere but
// at the axis. What a user sees (another calibration of the camera, the truth) is the pixel after
// the best rotation between the two frames; the rotation that P's change implies over the
// covered frame (least squares on a grid, `rotation`) is taken out, and its own covariance is the
// frame's orientation uncertainty. Beyond the views φ grows fast, and so does the uncertainty: it
// is what tells a user where more views are needed.
struct ProjectionUncertainty {
  OrthonormalBasis basis;      // the final fit's, over (u1, u2, level)
  Eigen::MatrixXd covariance;  // P's coefficients in that basis, pixel_x's then pixel_y's, px²
  double sigma = 0;            // the σ̂ it was scaled with, px per component
  model::CoreProjection core = model::CoreProjection::kPinhole;
  // ω = rotation · δc: the camera frame's rotation (radians, about x, y, z) that best explains a
  // change δc of P's coefficients over the covered frame (3 × 2m; set with the summary, empty
  // before: then nothing is taken out).
  Eigen::MatrixXd rotation;

  // The pixel's 2×2 covariance (px²) in the gauge's frame, for the ray whose core point is u.
  Eigen::Matrix2d InGaugeFrame(const Eigen::Vector2d& u, double level) const;
  // The same once the frame's best rotation is taken out; dpdu = ∂pixel/∂u of P there.
  Eigen::Matrix2d AtU(const Eigen::Vector2d& u, double level, const Eigen::Matrix2d& dpdu) const;
  // The covariance of the camera frame's orientation (rad²).
  Eigen::Matrix3d RotationCovariance() const;
  // At a pixel of `model`, through its ray, the frame's rotation taken out: sqrt(trace / 2), the
  // RMS per component (px); nullopt where no ray reaches the pixel.
  std::optional<double> SigmaAt(const model::CameraModel& model, const Eigen::Vector2d& pixel,
                                double level) const;
};

// The predicted uncertainty over the frame: sqrt(trace / 2) of the pixel covariance at the centres
// of cells `step` px wide, row by row; NaN where no ray reaches the pixel.
struct UncertaintyGrid {
  int step = 16, cols = 0, rows = 0;
  std::vector<double> sigma;
  double At(int col, int row) const { return sigma[static_cast<size_t>(row * cols + col)]; }
  Eigen::Vector2d Pixel(int col, int row) const {
    return {(col + 0.5) * step - 0.5, (row + 0.5) * step - 0.5};
  }
};

// A used corner's residual at the final model: observed − P(u), px.
struct CameraCornerResidual {
  int view = 0;  // index into model.views
  Eigen::Vector2d pixel = Eigen::Vector2d::Zero();
  Eigen::Vector2d residual = Eigen::Vector2d::Zero();
};

struct CameraCalibration {
  model::CameraModel model;
  std::vector<CameraCornerResidual> residuals;
  std::vector<CameraDegreeTrial> trials;  // empty with explicit degrees
  // Absent when the corners leave no degrees of freedom for σ̂.
  std::optional<ProjectionUncertainty> uncertainty;
  UncertaintyGrid uncertainty_grid;              // empty without the uncertainty
  int degree = 0, radial = 0, level_degree = 0;  // the chosen P (its core is model.core)
  int terms = 0;                                 // its free terms per component, before the gauge
  int inverse_degree = 0;
  std::vector<double> rms_history;  // after each alternation of the final fit
  std::vector<std::string> notes;   // what was excluded and why, the initialisation's choice
  // Why model.photometry is absent, when it is (AddFramePhotometry, camera/frame_photometry.h).
  std::string photometry_note;
  // With the cross-check: the joint Ceres solution as a camera model (its forward map and poses;
  // the inverse is the alternation's, a start for Newton on the joint forward map).
  std::optional<model::CameraModel> joint;
  double fit_ms = 0, init_ms = 0, crosscheck_ms = 0;
};

// The views (pose ids) of a set of detections, in order of first appearance.
std::vector<std::string> CameraViews(const detect::ManifestDetection& detections);

// Throws InputError for fewer than 2 usable views (6 corners or more, not on one line), views
// the lens cannot be fitted to at all (the estimate's NumericalFailure, with what to change), a
// non-planar board (board_z ≠ 0), explicit degrees the points cannot support, or an
// initialisation that fails. `progress(message)` may be empty.
CameraCalibration CalibrateCamera(const detect::ManifestDetection& detections,
                                  const CameraCalibrationOptions& options = {},
                                  const std::function<void(const std::string&)>& progress = {});

// The pose of a board seen by a calibrated camera, from corners with the model fixed: started
// from a PnP on the unprojected rays, refined on the pixels by Ceres. Throws InputError for
// fewer than 4 corners or when no start can be found.
model::ViewPose FitPose(const model::CameraModel& model, const std::vector<Eigen::Vector3d>& board,
                        const std::vector<Eigen::Vector2d>& pixel,
                        const std::vector<double>& level);

}  // namespace orthocal::camera
