#pragma once
// The main job: from detections to the forward and inverse maps.
//
//   forward  (board_x, board_y, level) → pixel_x, pixel_y, intensity
//   inverse  (pixel_x, pixel_y, intensity) → board_x, board_y, level
//
// Each component is its own polynomial, with its own exponent set and point set, fitted by the
// orthonormal recursive estimator (core):
//  * pixel_x, pixel_y on every detected corner of every capture;
//  * intensity on the corners' samples in the flats (plus the dark frame as level 0), or, without
//    flats, on the white-gap samples of the captures themselves;
//  * the inverse components on the forward estimates ŷ(n) = P̂(x(n)) at the corner lattice
//    (conclusion 3 of the method), fitted to the known x(n). The level inverse needs two levels
//    and an intensity; with one level there is none.
//
// Degrees: `auto` searches, per component, for the lowest leave-one-tag-out RMS over tensor sets
// and, for the forward components, total-degree sets over the board axes (all
// observations of a tag's four corners, every level and repeat, left out together: repeats of a
// pose, and the shared refinement of a tag's corners, would otherwise hide over-fitting).
// Explicit degrees are checked against the lattice.
//
// Outliers: an observation whose studentised leave-one-corner-out residual (over its own standard
// deviation, which is large where leaving the corner out means extrapolating to it) exceeds
// outlier_sigma robust sigmas (1.4826 × the median absolute value) is reported and excluded, and
// the component refitted with the same degrees (at most three rounds).

#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "orthocal/core/polynomial_fit.h"
#include "orthocal/detect/manifest_detection.h"
#include "orthocal/model/plane_model.h"
#include "orthocal/plane/capture_screening.h"

namespace orthocal::plane {

struct CalibrationOptions {
  // S1,S2,S3 for every forward component (nullopt: auto).
  std::optional<std::vector<int>> forward_degrees;
  std::optional<std::vector<int>> inverse_degrees;
  double q = 0.0;
  // 0 keeps every observation.
  double outlier_sigma = 6.0;
  // Largest degree auto tries along a board or pixel axis.
  int max_degree = 8;
  // Use the dark frame (a flat at level 0) as the intensity lattice's level-0 plane.
  bool use_dark = true;
  // Fit pixel_x and pixel_y only: no intensity, no inverse (compare's geometry folds).
  bool geometry_only = false;
  // Screen the captures first (calib/capture_screening.h): another pose, a wrong level, a
  // saturated flat.
  bool screen_captures = true;
};

// One degree choice the search evaluated.
struct DegreeTrial {
  std::vector<int> degrees;
  int terms = 0;
  double loo_rms = 0;    // leave-one-tag-out
  int board_total = -1;  // see FittedComponent
};

struct FittedComponent {
  std::string name;  // pixel_x, pixel_y, intensity, board_x, board_y, level
  std::string unit;  // px, DN, board units, level
  std::vector<int> degrees;
  // −1: the tensor set of `degrees`. Otherwise a total-degree set over the board (or pixel) axes:
  // x1^i x2^j x3^k with i + j ≤ board_total and k ≤ degrees[2] (degrees[0] = degrees[1] =
  // board_total). Written "t6,0".
  int board_total = -1;
  PolynomialFit fit;
  double loo_rms = 0;  // leave-one-tag-out
  double loo_max = 0;
  std::vector<DegreeTrial> trials;  // empty with explicit degrees
  int outliers = 0;
};

// An observation excluded from a fit (model::Outlier, as calib.json lists it).
using model::FindByName;
using model::Outlier;

struct Calibration {
  std::string manifest;
  target::TargetSpec target;
  int width = 0, height = 0, bit_depth = 8;
  std::vector<double> levels;    // capture levels, ascending
  std::string intensity_source;  // "flat", "white_gaps" or "none"
  bool dark_used = false;
  int cycles = 0;                        // captures per level (the minimum over levels)
  int corner_points = 0;                 // distinct board corners observed
  int observations = 0;                  // corner observations, all captures
  bool complete = false;                 // the geometric lattice is complete (tensor basis)
  std::vector<FittedComponent> forward;  // pixel_x, pixel_y[, intensity]
  std::vector<FittedComponent> inverse;  // board_x, board_y[, level]
  std::vector<std::string> inverse_inputs;
  Eigen::Matrix3d board_to_pixel = Eigen::Matrix3d::Identity();  // least-squares homography
  std::vector<Outlier> outliers;
  std::vector<ExcludedCapture> excluded_captures;  // by the screening, with the reasons
  std::vector<std::string> notes;                  // the screening's other findings
  double q = 0;
  const FittedComponent* Forward(const std::string& name) const {
    return FindByName(forward, name);
  }
  const FittedComponent* Inverse(const std::string& name) const {
    return FindByName(inverse, name);
  }
};

// Throws InputError for explicit degrees the lattice cannot support, or data that cannot be
// calibrated (no corners, too few to fit even degree 1). `progress(message)` may be empty.
Calibration Calibrate(const detect::ManifestDetection& detections,
                      const CalibrationOptions& options = {},
                      const std::function<void(const std::string&)>& progress = {});

// The label of a component's exponent set (ExponentSet::TensorWithPlaneTotal with
// FittedComponent::board_total): "4,6,0" for a tensor set, "t6,0" for board total degree 6 and
// level degree 0.
std::string DegreesLabel(const std::vector<int>& degrees, int board_total);

// "S1,S2,S3" → {S1, S2, S3}; "auto" → nullopt. Throws InputError naming `flag`.
std::optional<std::vector<int>> ParseDegrees(const std::string& text, const std::string& flag);

}  // namespace orthocal::plane
