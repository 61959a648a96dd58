#pragma once
// The calibration report: figures (PNG) and an index.html, for people who would rather look.
//
//  * distortion.png: the paper's figure. (a) each corner's deviation from the best homography,
//    i.e. the lens distortion the polynomial has to model; (b) its residual after the forward fit.
//    Both as arrows, each panel with its own stated scale.
//  * residuals.png: histograms of the forward residuals per component.
//  * vignetting.png: the forward intensity at the top level over the board, in the image frame.
//  * degrees.png: the leave-one-corner-out error of every degree the search tried.

#include <string>

#include "orthocal/detect/manifest_detection.h"
#include "orthocal/plane/calibration.h"
#include "orthocal/verdict/quality_verdict.h"

namespace orthocal::report {

// The command line every report written from now on names in its provenance line (the command-line
// tool sets it to its own argv).
void SetCommandLine(const std::string& command_line);

// Writes into `dir` (created if missing), every file through a temporary file and a rename, with
// the calibration's verdict (verdict::PlaneVerdict). Returns the path of index.html.
std::string WriteCalibrationReport(const std::string& dir, const plane::Calibration& calibration,
                                   const detect::ManifestDetection& detections,
                                   const verdict::Verdict& verdict);

}  // namespace orthocal::report
