#pragma once
// Figures of the camera report that stand alone: a panel with its title, and the photometry's
// response curves and vignetting. Private to the report module.

#include <string>

#include <opencv2/core/mat.hpp>

#include "orthocal/model/camera_model.h"

namespace orthocal::report {

// The panel under a title line and a smaller subtitle.
cv::Mat Titled(const cv::Mat& panel, const std::string& title, const std::string& subtitle);

// The fitted intensity against level at the centre and towards two corners of the frame.
cv::Mat ResponseCurves(const model::CameraModel& m);

// The photometry's vignetting over the frame, at `zoom` of the frame's size.
cv::Mat Vignetting(const model::CameraModel& m, double zoom);

}  // namespace orthocal::report
