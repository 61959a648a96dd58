#pragma once
// The camera calibration's report: figures (PNG) and an index.html.
//
//  * distortion.png: (a) the lens against its pinhole core over the frame, as arrows
//    from where a pinhole camera with the same axis and focal lengths would put each point to
//    where the lens puts it (the paper's figure, over the whole frame); (b) every corner's
//    residual at the final model;
//  * views.png: the RMS of every view (excluded ones in red);
//  * degrees.png: the cross-validation over views of every core and degree the search tried;
//  * coverage.png: (a) how many views cover each pixel, (b) the predicted projection uncertainty
//    over the frame (camera_calibration.h);
//  * worst_views.png: the residuals of the four views with the largest RMS, as vector plots;
//  * photometry.png (with the frame's photometry): the relative sensitivity over the frame.

#include <string>

#include "orthocal/camera/camera_calibration.h"
#include "orthocal/verdict/quality_verdict.h"

namespace orthocal::report {

// Writes into `dir` (created if missing), every file through a temporary file and a rename, with
// the model's verdict (verdict::CameraVerdict). Returns the path of index.html.
std::string WriteCameraReport(const std::string& dir, const camera::CameraCalibration& calibration,
                              const verdict::Verdict& verdict);

}  // namespace orthocal::report
