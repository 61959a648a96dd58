#pragma once
// The lens shape (core projection, total degree, radial degree, level degree) by cross-validation
// over views, at fixed poses. Private to the camera module.

#include <map>
#include <optional>
#include <tuple>
#include <vector>

#include "lens_problem.h"
#include "orthocal/camera/camera_calibration.h"

namespace orthocal::camera {

// The pinhole core is a candidate while every ray is within this angle of the axis (beyond it
// tan θ stretches the periphery so far that a polynomial in it is poorly conditioned), and the
// start while every ray is within the second.
constexpr double kPinholeMaxAngle = 75.0 * M_PI / 180.0;
constexpr double kPinholeStartAngle = 55.0 * M_PI / 180.0;

// Cross-validation by view in closed form at the fit's poses: each view's corners left out of P
// ((I − H_GG)⁻¹ e_G per component), its pose refitted (linearised) to the left-out prediction
// on half of its corners and scored on the other half, and the other way round. Returns the RMS
// per observation (Euclidean); +inf when a view alone determines part of P. The fit must have
// its basis values.
double ViewCrossValidation(const std::vector<BoardView>& views, const LensFit& f, double q);

// One search over lens shapes at the views' current poses. Every shape it scores is appended to
// *trials (finite scores only), and the choice is the fewest terms within kLensShapeTolerance of
// the best score (model_selection.h). Scores are computed ahead on both cores for the shapes the
// search is about to consider and taken in its own order, so that the trials and the choice do
// not depend on the threads.
class ShapeSearch {
 public:
  ShapeSearch(const std::vector<BoardView>& views, const Gauge& gauge,
              const CameraCalibrationOptions& options, int max_level_degree,
              std::vector<CameraDegreeTrial>* trials);

  // The full search from `start`: every allowed core at five shapes, then the cores within 3 %
  // of the best with every total degree (up to 7, and beyond while it helps) and radial
  // extensions of the low degrees (until two in a row bring nothing), then the level degrees;
  // with explicit degrees, those at every allowed core. Throws InputError when no shape can be
  // scored.
  LensShape Full(const LensShape& start);
  // Only the neighbours of `around`: its core, degree ± 1, radial degree ± 2, then the level
  // degrees.
  LensShape Around(const LensShape& around);

 private:
  using Key = std::tuple<int, int, int, int>;  // core, degree, radial, level degree
  static Key KeyOf(const LensShape& s);
  static LensShape ShapeOf(const Key& k);

  LensShape Run(const LensShape& start, const std::optional<LensShape>& around);
  bool Allowed(const LensShape& s) const;
  double Evaluate(const LensShape& s) const;
  // The score Consider would give, without recording it (safe on several threads while nothing
  // is recorded).
  double ScoreOf(const LensShape& s) const;
  void Prefetch(const std::vector<LensShape>& shapes);
  double Consider(const LensShape& s);
  // The stages of the full search at level degree k.
  std::vector<model::CoreProjection> SampleCores(const std::vector<model::CoreProjection>& cores,
                                                 int k);
  std::vector<LensShape> DegreesNeeded(model::CoreProjection core, int k) const;
  void ScanDegrees(const std::vector<model::CoreProjection>& kept, int k);
  void ScanRadial(const std::vector<model::CoreProjection>& kept, int k);

  const std::vector<BoardView>& views_;
  const Gauge& gauge_;
  const CameraCalibrationOptions& options_;
  const int max_level_degree_;
  const int points_;
  std::vector<CameraDegreeTrial>* trials_;
  std::map<Key, double> tried_, ahead_;
  std::map<model::CoreProjection, double> core_best_;
  std::map<model::CoreProjection, int> core_best_degree_;
  LensShape best_;
  double best_score_ = 0;
};

}  // namespace orthocal::camera
