#pragma once
// Outliers of the camera fit: single corners whose studentised residual is beyond
// options.outlier_sigma robust sigmas, and whole views only when most of their corners are, in
// rounds that are taken back when they would exclude too much. Private to the camera module.

#include <string>
#include <vector>

#include "alternation.h"
#include "lens_problem.h"
#include "orthocal/camera/camera_calibration.h"
#include "orthocal/detect/manifest_detection.h"

namespace orthocal::camera {

// More outlier corners than this fraction at once means the model, not the corners, is wrong:
// none are excluded then.
constexpr double kMaxOutlierFraction = 0.05;
// Nor are more than this fraction of the views (or more than one, of fewer than 8) at once.
constexpr double kMaxOutlierViewFraction = 0.125;

// Outlier corners, and the views most of whose corners are outliers, of a converged fit (with
// basis values). A corner is an outlier when its studentised residual in either component is
// beyond options.outlier_sigma robust sigmas; a view goes whole only when more than half of its
// corners are (another board, a board that moved), and so does a view left with fewer than
// kMinViewCorners corners, named as such. Corners excluded in an earlier round whose residual is
// back within the threshold (their view's pose is no longer pulled by its bad corners) are
// restored first, and judged no further in that round. Marks them (in *views, with a note in
// *notes and, for corners, an entry in *outliers) and returns how many changed (a view counts
// once).
int MarkOutliers(std::vector<BoardView>* views, const detect::ManifestDetection& detections,
                 const LensFit& f, const CameraCalibrationOptions& options,
                 std::vector<model::Outlier>* outliers, std::vector<std::string>* notes);

// Up to `rounds` rounds of MarkOutliers on the estimate's fit, each re-converged; a round that
// finds more than kMaxOutlierFraction of the corners, or kMaxOutlierViewFraction of the views,
// is taken back, with a note. Returns whether
// any round excluded something (the shape search is then run again). Throws InputError when
// fewer than 2 views are left. Nothing happens with options.outlier_sigma 0.
bool ExcludeOutliers(LensEstimate* e, int rounds, const detect::ManifestDetection& detections,
                     const CameraCalibrationOptions& options, const Progress& say);

}  // namespace orthocal::camera
