#pragma once
// The alternation at a fixed lens shape: the poses given P (one small Ceres problem per view),
// P given the poses (closed form, lens_problem.h's FitLens), and a coupled Gauss–Newton step on
// all poses at once with P eliminated, until the RMS settles. Private to the camera module.

#include <functional>
#include <map>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "lens_problem.h"
#include "orthocal/camera/camera_calibration.h"

namespace orthocal::camera {

// Poses given P, per view (Ceres), on both cores.
void SolvePoses(std::vector<BoardView>* views, const LensFit& f);

// ∂P/∂pose of every used corner of every used view, in the rows of f: 2 rows per corner, 6
// columns (the corner's own view), row-major.
std::vector<double> PoseJacobians(const std::vector<BoardView>& views, const LensFit& f);

// The linearised joint problem at a fit (with values), P eliminated: the reduced normal matrix S
// over the poses (and the lens's axis, with radial terms), the reduced gradient g, and per
// component the pieces that give P's change from the poses' (M). alternation.cc gives the
// formulas.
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

CoupledSystem BuildCoupledSystem(const std::vector<BoardView>& views, const LensFit& with_values,
                                 const Gauge& gauge, double q);

// One coupled correction of every pose (and the axis): taken, with Levenberg–Marquardt damping
// where needed, only when it lowers the RMS. Returns whether it did; *views, *f and *gauge are
// unchanged otherwise. *f is the fit at *views; its basis values are used when it has them.
bool CoupledStep(std::vector<BoardView>* views, LensFit* f, Gauge* gauge, double q);

// Alternation at a fixed shape until the RMS changes by less than options.tolerance_px and no
// corner's fitted pixel moves by more than 100 times it (at most options.max_iterations; *capped,
// when given, says whether that cap stopped it). The views' poses are the start and receive the
// result; *history gets the RMS after each turn.
LensFit Converge(std::vector<BoardView>* views, const LensShape& shape, Gauge* gauge,
                 const CameraCalibrationOptions& options, std::vector<double>* history,
                 bool* capped = nullptr);

// The estimate in progress, which the stages after the start take and hand on: the views (their
// poses and used corners), the gauge, P's shape and its fit at the poses, the RMS after each turn
// of the last alternation, the outliers excluded and the notes on what was excluded and why.
struct LensEstimate {
  std::vector<BoardView> views;
  Gauge gauge;
  LensShape shape;
  LensFit fit;
  std::vector<double> history;
  std::vector<model::Outlier> outliers;
  std::vector<std::string> notes;
};

using Progress = std::function<void(const std::string&)>;

// Converge above on the estimate's views, gauge and shape, into its fit and history; a note
// when the cap stopped it.
void Converge(LensEstimate* e, const CameraCalibrationOptions& options, const Progress& say);

}  // namespace orthocal::camera
