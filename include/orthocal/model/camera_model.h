#pragma once
// The camera model: a lens calibrated over the whole frame from many views of a board, as
// calib.json version 2 holds it (docs/formats.md, "model": "camera").
//
//   camera frame point p ──core──▶ u = (u1, u2) ──P(u, level)──▶ pixel
//
//  * The core projection is fixed (no parameters) and radial: u = g(θ) (cos φ, sin φ) for a ray
//    at angle θ from the optical axis and φ about it, with
//      pinhole        g = tan θ        (u = (x/z, y/z); θ < 90°)
//      equidistant    g = θ            (θ < 180°)
//      stereographic  g = 2 tan(θ/2)   (u = 2 (x, y) / (|p| + z); every direction but backwards).
//    Near the axis all three are u ≈ (x/z, y/z). The choice matters because P is a global
//    polynomial: OpenCV's Brown–Conrady lens is exactly a polynomial of degree 5 (7 with k3) in
//    the pinhole core, and a Kannala–Brandt fisheye exactly one of degree 9 in the equidistant
//    core, while each is a slowly converging series in the other cores (the pinhole image has a
//    pole at θ = 90°, which sits at u = 2 in the stereographic plane). Calibration chooses the
//    core, with the degrees, by cross-validation over views; stereographic is there for lenses
//    past 180°.
//  * P is one polynomial per pixel component in (u1, u2, level), fitted in a basis orthonormal
//    on the observed u points: the paper's method on a scattered lattice.
//  * The inverse Q: (pixel_x, pixel_y, level) → (u1, u2) is fitted on the forward estimates
//    (the method's conclusion 3); unprojection is Q, refined by Newton steps on P.
//  * The gauge. A rotation of the camera frame can be traded against the poses and P's low
//    terms. It is fixed by P(0, gauge_level) = principal_point (the optical axis meets the
//    image there) and ∂pixel_y/∂u1 (0, gauge_level) = 0 (the camera's x axis runs along the
//    pixel rows at the centre), as OpenCV's upper-triangular K fixes it.
//
// Pixel convention: OpenCV's, (0,0) is the centre of the top-left pixel. Camera frame: x right,
// y down, z forward.

#include <algorithm>
#include <cmath>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "orthocal/model/plane_model.h"

namespace orthocal::model {

enum class CoreProjection { kPinhole, kEquidistant, kStereographic };

// "pinhole", "equidistant", "stereographic".
std::string CoreName(CoreProjection core);
// The inverse of CoreName; nullopt for another name.
std::optional<CoreProjection> CoreFromName(const std::string& name);
// The core's largest angle from the axis, radians (pinhole 90°, equidistant 180°, stereographic
// 180°, approached but not reached).
double CoreMaxAngle(CoreProjection core);

// u of a camera-frame point, and du/dp when asked. Outside the core's domain (p = 0, or beyond
// its largest angle) the result is not finite.
Eigen::Vector2d CoreFromPoint(CoreProjection core, const Eigen::Vector3d& p,
                              Eigen::Matrix<double, 2, 3>* jacobian = nullptr);
// The unit ray of u. Defined for every u in the core's range (equidistant: |u| < π).
Eigen::Vector3d CoreRay(CoreProjection core, const Eigen::Vector2d& u);

// The stereographic core: u = 2 (x, y) / (|p| + z), ray (u1, u2, 1 − |u|²/4) / (1 + |u|²/4).
Eigen::Vector2d Stereographic(const Eigen::Vector3d& p,
                              Eigen::Matrix<double, 2, 3>* jacobian = nullptr);
Eigen::Vector3d StereographicRay(const Eigen::Vector2d& u);

// p_camera = R(rotation) · p_board + translation (camera_from_board); rotation is an
// angle-axis vector in radians, as OpenCV's rvec.
struct ViewPose {
  Eigen::Vector3d rotation = Eigen::Vector3d::Zero();
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();
  Eigen::Matrix3d RotationMatrix() const;
  Eigen::Vector3d Apply(const Eigen::Vector3d& board) const {
    return RotationMatrix() * board + translation;
  }
};

struct CameraView {
  std::string id;                   // the pose id of the manifest (or corners file)
  std::vector<std::string> images;  // its captures
  ViewPose camera_from_board;
  int corners = 0;  // corner observations used in the fit
  double rms = 0;   // their residual RMS, px (for an excluded view: at the final model)
  bool excluded = false;
  std::string note;                   // why it was excluded
  std::vector<Eigen::Vector2d> hull;  // the convex hull of its corners, px, counter-clockwise
};

struct CameraSummary {
  std::string initialisation;         // the OpenCV model the poses started from
  double initial_rms = 0;             // its RMS, px
  int iterations = 0;                 // alternations of poses given P and P given the poses
  double rms = 0;                     // all used corners, px (Euclidean)
  std::optional<double> noise_sigma;  // per component, px
  double view_cv_rms = 0;             // cross-validation by view: held-out views, px
  int corners = 0;                    // distinct (view, tag, corner) points used
  int observations = 0;               // corner observations used
  double coverage = 0;                // fraction of the frame's pixels inside some view's hull
  // Q alone, and Q + Newton, over a grid of the covered frame: |P(Q(pixel)) − pixel|, px.
  double round_trip_rms = 0, round_trip_max = 0, newton_max = 0;
  // The joint Ceres refinement against the alternation, over the covered frame, px.
  std::optional<double> crosscheck_rms, crosscheck_max;
  // The predicted projection uncertainty (camera/camera_calibration.h), px per component: at the
  // frame's centre, the worst of its four corners (24 px in from each), and the median and the
  // largest over the covered frame (the frame's best rotation taken out); and the camera
  // frame's own orientation uncertainty, degrees (RMS over its three axes).
  std::optional<double> uncertainty_center, uncertainty_corners, uncertainty_covered_median,
      uncertainty_covered_max, uncertainty_rotation_deg;
};

// The camera's photometry over the whole frame, from the flats of every view (or the white gaps
// of its captures): the level (the
// true relative radiance of the target's white, in the manifest's level units) that gives a
// measured intensity at a pixel, vignetting and response together, and its inverse.
//  * `level` over (pixel_x, pixel_y, intensity) is the primary fit: at a fixed pixel the level is
//    a smooth power of the intensity (gamma 2.2: I^2.2), which a polynomial follows closely,
//    while the intensity as a function of the level (L^(1/2.2)) is steep at low levels.
//  * `intensity` over (pixel_x, pixel_y, level) is fitted to the same samples; it is the start of
//    Newton on `level`, which Intensity() refines to the exact inverse.
struct FramePhotometry {
  ModelComponent level;                         // inputs pixel_x, pixel_y, intensity (DN)
  ModelComponent intensity;                     // inputs pixel_x, pixel_y, level
  double intensity_min = 0, intensity_max = 0;  // DN, of the samples
  double level_min = 0, level_max = 0;
  int samples = 0, flats = 0;
  int white_samples = 0;    // of the samples, white gaps of views without flats
  int excluded = 0;         // samples left out as gross outliers (beyond 6 robust sigmas)
  double level_rms = 0;     // the fit's residual, relative to the level (RMS)
  double level_cv_rms = 0;  // held out by view (two folds), relative
  // The samples' own scatter (relative, RMS), from the differences of neighbouring samples'
  // residuals, where the model's error is the same: noise, not the model's.
  double level_noise_rms = 0;
  // "joint": every term in (pixel, intensity); "separable": chosen as a response in log
  // intensity times a vignetting over the frame, which the joint polynomial stands for.
  std::string structure = "joint";
  // The chosen structure's own degrees: in the pixel, and in intensity (joint) or log intensity
  // (separable; `level` then stands for it at degrees of its own).
  int structure_pixel_degree = 0, structure_intensity_degree = 0;
  // The model's own level error against the true levels (relative, RMS): the variance the
  // samples' noise and the captures' biases leave in it, and its bias, seen in what held-out
  // views of the two halves have in common (camera/frame_photometry.h).
  double level_error = 0;
  // Two levels only, whose intensities lie further apart (in log intensity) than vignetting
  // spreads each: the response between them is not measured but assumed, the structure's curve
  // through them. The verdict warns.
  bool response_assumed = false;
  // Held out by level (three levels or more): each inner level against the model fitted without
  // it, relative RMS less the samples' scatter; across twice the calibration's gap, so above what
  // a level between the captured ones gets. nullopt with fewer levels.
  std::optional<double> level_cv_by_level;
};

struct CameraModel {
  std::string source;    // the file it was read from, or what it was fitted to
  std::string manifest;  // the manifest or corners file it was fitted to
  int width = 0, height = 0, bit_depth = 8;
  std::vector<double> levels;
  std::string target_json;
  std::string board_units = "m";
  double q = 0;
  CoreProjection core = CoreProjection::kStereographic;
  // How P was chosen: every term of total degree ≤ lens_degree, and above that, up to
  // lens_radial_degree, radial terms only, t1·|t|^(2k) in pixel_x and t2·|t|^(2k) in pixel_y (the
  // components' exponents hold all monomials up to
  // lens_radial_degree; what they evaluate is the same either way).
  int lens_degree = 0, lens_radial_degree = 0;
  Eigen::Vector2d principal_point = Eigen::Vector2d::Zero();
  double gauge_level = 1.0;
  std::vector<ModelComponent> forward;  // pixel_x, pixel_y over (u1, u2, level)
  std::vector<ModelComponent> inverse;  // u1, u2 over (pixel_x, pixel_y, level)
  std::vector<CameraView> views;
  std::vector<Outlier> outliers;  // corners excluded (component "pixel")
  CameraSummary summary;
  std::optional<FramePhotometry> photometry;  // with flats at two levels or more

  // The level whose white gives `intensity` (DN) at `pixel` (needs photometry).
  double Level(const Eigen::Vector2d& pixel, double intensity) const;
  // The intensity (DN) the level gives at the pixel: Newton on Level() from the intensity
  // polynomial; nullopt when it does not converge.
  std::optional<double> Intensity(const Eigen::Vector2d& pixel, double level) const;

  // The level the geometry is evaluated at by default: the top level.
  double DefaultLevel() const { return levels.empty() ? 1.0 : levels.back(); }
  // P(u, level), and ∂pixel/∂u when asked.
  Eigen::Vector2d Forward(const Eigen::Vector2d& u, double level,
                          Eigen::Matrix2d* jacobian = nullptr) const;
  // Q(pixel, level): the inverse polynomial alone.
  Eigen::Vector2d InverseApprox(const Eigen::Vector2d& pixel, double level) const;
  // The pixel of a camera-frame point; nullopt for p = 0 or beyond the core's largest angle.
  std::optional<Eigen::Vector2d> Project(const Eigen::Vector3d& p, double level) const;
  // u of a pixel: Q, then Newton on P (a step halved while it does not reduce the residual)
  // until |P(u) − pixel| < 1e-9 px; nullopt when that fails in 30 steps (far outside the
  // calibrated frame, or past a fold of P).
  std::optional<Eigen::Vector2d> UnprojectToU(const Eigen::Vector2d& pixel, double level) const;
  // The unit ray of a pixel (see UnprojectToU).
  std::optional<Eigen::Vector3d> Unproject(const Eigen::Vector2d& pixel, double level) const;
  // Inside the convex hull of some used view's corners: where the model was fitted.
  bool Covered(const Eigen::Vector2d& pixel) const;
};

// A set of convex polygons (the views' hulls) for many inside tests: each polygon's bounding box
// is checked first.
class CoverageIndex {
 public:
  explicit CoverageIndex(std::vector<std::vector<Eigen::Vector2d>> hulls);
  // The used views' pixel hulls of a camera model.
  static CoverageIndex OfViews(const std::vector<CameraView>& views);
  bool Inside(const Eigen::Vector2d& point) const;

 private:
  std::vector<std::vector<Eigen::Vector2d>> hulls_;
  std::vector<Eigen::Vector4d> boxes_;  // min x, min y, max x, max y
};

// True when `point` is inside the convex polygon `hull` (counter-clockwise, or clockwise) or on
// its edge.
bool InsideConvexPolygon(const std::vector<Eigen::Vector2d>& hull, const Eigen::Vector2d& point);
// The convex hull of points, counter-clockwise (Andrew's monotone chain); fewer than 3 distinct
// points give what there is.
std::vector<Eigen::Vector2d> ConvexHull(std::vector<Eigen::Vector2d> points);

}  // namespace orthocal::model
