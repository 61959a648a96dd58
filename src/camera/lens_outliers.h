#pragma once
// Outliers of the camera fit: views far beyond the rest, or else single corners whose studentised
// residual is beyond options.outlier_sigma robust sigmas, in rounds that are taken back when they
// would exclude too much. Private to the camera module.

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

// Outlier views, or else outlier corners, of a converged fit (with basis values). A view is an
// outlier when its RMS is beyond 3× the median view's and 10 robust spreads above it (with 4
// views or more); views go first, and single corners are judged only when no view was excluded.
// A view left with fewer than kMinViewCorners corners goes too. Marks them (in *views, with a
// note in *notes and, for corners, an entry in *outliers) and returns how many were found.
int MarkOutliers(std::vector<BoardView>* views, const detect::ManifestDetection& detections,
                 const LensFit& f, const CameraCalibrationOptions& options,
                 std::vector<model::Outlier>* outliers, std::vector<std::string>* notes);

// Up to `rounds` rounds of MarkOutliers on the estimate's fit, each re-converged; a round that
// finds more than kMaxOutlierFraction of the corners is taken back, with a note. Returns whether
// any round excluded something (the shape search is then run again). Throws InputError when
// fewer than 2 views are left. Nothing happens with options.outlier_sigma 0.
bool ExcludeOutliers(LensEstimate* e, int rounds, const detect::ManifestDetection& detections,
                     const CameraCalibrationOptions& options, const Progress& say);

}  // namespace orthocal::camera
