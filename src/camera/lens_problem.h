#pragma once
// The camera calibration's problem, private to the camera module: the corners of each view, the
// views and their poses, the gauge, what P is (its core and degrees: the lens shape) and P fitted
// at the views' poses (the lens fit). Every stage of camera_calibration.h works on these:
//   camera_start.h           the start: poses, the gauge's principal point, the first shape
//   alternation.h            P and the poses by alternation, with the coupled correction
//   shape_search.h           the core and degrees by cross-validation over views
//   lens_outliers.h          outlier views and corners, in rounds that can be taken back
//   lens_inverse.h           the inverse Q: (pixel, level) → u
//   lens_uncertainty.h       the projection uncertainty
//   joint_crosscheck.h       the joint Ceres refinement that cross-checks the alternation

#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "lens_residuals.h"
#include "orthocal/core/axis_scaling.h"
#include "orthocal/core/exponent_set.h"
#include "orthocal/core/parallel_for.h"
#include "orthocal/core/scattered_fit.h"
#include "orthocal/detect/manifest_detection.h"
#include "orthocal/model/camera_model.h"

namespace orthocal::camera {

// The fewest corners a view needs for its pose to be determined well.
constexpr int kMinViewCorners = 6;

// One corner of a view at one level.
struct Observation {
  int capture = 0, tag = 0, corner = 0;
  int key = 0;  // the physical corner within its view (tag · 4 + corner), for split halves
  Eigen::Vector3d board = Eigen::Vector3d::Zero();
  double level = 1.0;
  Eigen::Vector2d pixel = Eigen::Vector2d::Zero();
  bool used = true;  // false once it is an outlier
};

// One pose of the board: its corners at every level, and its pose once estimated. (BoardView:
// classical::View is the view of OpenCV's models, classical/opencv_camera.h.)
struct BoardView {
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
    int n = 0;
    for (const Observation& o : obs) n += o.used ? 1 : 0;
    return n;
  }
};

// The used corners of the used views.
int UsedPoints(const std::vector<BoardView>& views);
// The views that are not excluded.
int UsedViews(const std::vector<BoardView>& views);

// The views of a set of detections: one per pose id, in order of first appearance.
std::vector<BoardView> ViewsOf(const detect::ManifestDetection& detections);

// True when the view's board points do not all lie on one line.
bool SpansThePlane(const BoardView& v);

// The largest angle of a used corner's ray from the axis, at the views' poses.
double WidestRay(const std::vector<BoardView>& views);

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

// What P is: its core projection and degrees. Every term of total degree ≤ `degree` over the
// scaled (u1, u2), and above that, up to `radial`, only the radial term of odd degree 2k + 1 along
// the component's own axis, t1·|t|^(2k) in pixel_x and t2·|t|^(2k) in pixel_y: what a
// rotationally symmetric lens adds at high order, at one term a degree where the full set adds
// g + 1. Each term times level^l, l ≤ level_degree.
struct LensShape {
  model::CoreProjection core = model::CoreProjection::kPinhole;
  int degree = 6, radial = 6, level_degree = 0;
  bool operator==(const LensShape& o) const {
    return core == o.core && degree == o.degree && radial == o.radial &&
           level_degree == o.level_degree;
  }
};

// The monomials P is written in: every term of total degree ≤ degree over (u1, u2), times
// level^l for l ≤ level_degree.
ExponentSet LensExponents(int degree, int level_degree);
ExponentSet LensExponents(const LensShape& s);  // up to its radial degree

// P's free terms per component (before the gauge).
int LensTerms(int degree, int level_degree);
int LensTerms(const LensShape& s);

// "pinhole degree 5 + radial to 9, level degree 1", and "5+r9".
std::string ShapeLabel(const LensShape& s);
std::string ShapeDegrees(const LensShape& s);

// The rows R with R a = 0 that keep component k's terms of degree g in (degree, radial] radial
// (lens_problem.cc says how).
Eigen::MatrixXd RadialConstraints(const ExponentSet& e, const LensShape& s, int component);

// P fitted to the used corners of the used views at their poses.
struct LensFit {
  LensShape shape;
  ScatteredFit fit;
  Eigen::MatrixXd x;                      // (u1, u2, level) of each row
  std::vector<std::pair<int, int>> rows;  // (view, observation) of each row
  double rms = 0;                         // Euclidean, per observation
  Lens lens() const { return Lens::Of(shape.core, fit.map); }
};

// P given the poses, in closed form (FitScattered: the basis orthonormal on the observed u, the
// gauge as constraints, the radial rows beyond the total degree). With `values`, the fit keeps
// the basis values at the points (what cross-validation and the coupled step need). Throws
// NumericalFailure when a corner lies outside the core at its pose, or when the points cannot
// support the shape.
LensFit FitLens(const std::vector<BoardView>& views, const LensShape& shape, const Gauge& gauge,
                double q, bool values);
// `f`, the fit of `shape` at the views, itself when it has its basis values; otherwise it fitted
// again with them, into *refit. Not a copy of f either way.
const LensFit& WithValues(const LensFit& f, const std::vector<BoardView>& views, const Gauge& gauge,
                          double q, std::optional<LensFit>* refit);

// Row indices of a fit, per view.
std::map<int, std::vector<int>> RowsByView(const LensFit& f);

// Per-view RMS (Euclidean, per observation) of a fit.
std::map<int, double> ViewRms(const LensFit& f);

// Runs work(v) for every used view, on both cores.
template <class Work>
void ForEachUsedView(const std::vector<BoardView>& views, const Work& work) {
  std::vector<int> todo;
  for (size_t v = 0; v < views.size(); ++v) {
    if (!views[v].excluded) todo.push_back(static_cast<int>(v));
  }
  ParallelFor(static_cast<int>(todo.size()), [&](int i) { work(todo[static_cast<size_t>(i)]); });
}

// One component of a 2-output map as a calib.json component.
model::ModelComponent Component(const PolynomialMap& map, int k, const std::string& name,
                                const std::string& unit, const std::vector<std::string>& inputs,
                                std::vector<int> degrees, int total);

// P's two components (pixel_x, pixel_y over u1, u2, level) as calib.json components.
std::vector<model::ModelComponent> ForwardComponents(const PolynomialMap& map,
                                                     const LensShape& shape);

// A grid of pixels over the frame, `step` px apart.
std::vector<Eigen::Vector2d> FrameGrid(int width, int height, double step);

}  // namespace orthocal::camera
