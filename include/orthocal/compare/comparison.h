#pragma once
// `orthocal compare`: orthocal's estimator against Ceres and the classical solvers, on the same
// detections, scored on points no method was fitted to.
//
// Geometry (px): K-fold by tag. Tags in id order go round-robin into K folds (tag i of the sorted
// ids into fold i mod K; a chessboard's inner corners play the tags' part); each method is fitted
// on the other folds' corners and predicts the held-out fold's pixels. The same folds serve every
// method. The error of a point is its Euclidean distance in px. Held-out corners inside the
// convex hull of the fold's training corners (on the board) make the held-out figures; those
// outside it (a held-out tag on the board's edge) are extrapolation, and are reported apart as
// `outside_*`: orthocal's maps are for the calibrated domain, and say so where they leave it.
//  * orthocal: the recursive estimator, degrees by leave-one-tag-out within the training tags, no
//    outlier exclusion, so that it sees exactly Ceres's data;
//  * orthocal-rejecting: the same with calibrate's outlier exclusion (CalibrationOptions);
//  * ceres, ceres-cauchy: the same polynomial (the fold's exponents and scaling) solved by Ceres,
//    plainly and under a Cauchy loss of scale 2.385 robust σ (1.4826 × the median absolute
//    residual of the plain fit), per component;
//  * opencv-5, -rational-8, -thinprism-12, -fisheye-4 (opencv_camera.h for the flags): every
//    capture of a single-pose set is one view together (their poses are one); with
//    "poses": "multi" every capture is its own view, and only these rows are computed.
//
// Photometry (% of the true level): leave-one-level-out over the capture levels that have a flat
// and lie strictly inside the range of the flats' levels (the dark frame included), so that no
// method extrapolates. A point is a corner observation in the held-out level's captures, with its
// flat's intensity I there; each method recovers the level L̂ from (pixel, I), and the error is
// 100·(L̂ − L)/L.
//  * orthocal: calibrate on the other levels (captures, flats, dark), then its level inverse;
//  * flat-field: L̂ = L'·(I − D)/(F' − D) with F' the nearest remaining level's flat at the corner
//    and D the dark frame there (0 without one);
//  * opencv-debevec, opencv-robertson: the response R fitted on the first capture of each
//    remaining level (levels as exposure times: the board's black and white span the values; a
//    flat alone spans only its vignetting), then L̂ = L'·R(I)/R(F'): the response linearises,
//    the nearest flat is the gain map.
//
// Per row: `params`, `fit_rms` (on every point, of the fit to every point: 0 by construction for
// the flat-field methods at their own flats), `heldout_rms`/`heldout_max` (pooled over folds or
// levels), and `fit_ms`, the wall time of the fit to every point (orthocal: at its chosen
// degrees; `search_ms` adds the degree search). Timings are the only outputs that vary between
// runs.

#include <array>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "orthocal/camera/camera_calibration.h"
#include "orthocal/detect/capture_manifest.h"
#include "orthocal/detect/manifest_detection.h"
#include "orthocal/plane/calibration.h"

namespace orthocal::compare {

struct CompareOptions {
  int folds = 5;
  // orthocal's forward degrees in every fold (nullopt: auto per fold).
  std::optional<std::vector<int>> degrees;
  // Multi-view sets: how orthocal calibrates in every fold (its degrees, core, … ; auto by
  // default).
  camera::CameraCalibrationOptions camera;
  double outlier_sigma = 6.0;  // orthocal-rejecting's
  // Geometry, photometry, or both.
  bool geometry = true;
  bool photometry = true;
};

struct ComparisonRow {
  std::string method;
  std::string kind;  // "geometry" or "photometry"
  std::string unit;  // "px" or "%"
  int params = 0;
  double fit_rms = 0, heldout_rms = 0, heldout_max = 0, fit_ms = 0;
  std::optional<double> search_ms;
  int fit_points = 0, heldout_points = 0;
  // Geometry: held-out points outside the convex hull of the fold's training corners (on the
  // board), where scoring is extrapolation. They are not in heldout_rms / heldout_max.
  double outside_rms = 0, outside_max = 0;
  int outside_points = 0;
  std::string note;   // degrees, flags, loss scale …
  std::string error;  // non-empty when the method failed; the figures are then meaningless
  // Classical camera models only.
  std::optional<std::array<double, 4>> intrinsics;  // fx, fy, cx, cy
  std::vector<double> dist;
};

struct Comparison {
  std::string manifest;
  int folds = 0;
  bool multi_pose = false;
  int width = 0, height = 0;
  int captures = 0, tags = 0, observations = 0;
  int views = 0;     // multi-view sets: the poses, folded by view; a rig: its moments
  bool rig = false;  // a rig's corners: folded by moment, scored across cameras
  int cameras = 0;   // a rig's
  std::vector<double> heldout_levels;
  std::vector<ComparisonRow> rows;
  std::vector<std::string> notes;  // why a part was skipped, and similar
  const ComparisonRow* Row(const std::string& method) const;
};

// Throws InputError for --folds outside [2, tags], or detections without corners.
Comparison Compare(const detect::CaptureManifest& manifest,
                   const detect::ManifestDetection& detections, const CompareOptions& options = {},
                   const std::function<void(const std::string&)>& progress = {});

// {"format": "orthocal-comparison", "version": 1, …, "rows": [{method, kind, params, fit_rms,
// heldout_rms, heldout_max, fit_ms, …}]}; failed methods have null figures and an "error".
std::string ToJson(const Comparison& comparison);
// The table for a terminal.
std::string ToText(const Comparison& comparison);

}  // namespace orthocal::compare
