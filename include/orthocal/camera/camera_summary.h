#pragma once
// The figures of a camera calibration that its summaries show, computed once: calibrate's text
// and --json and the camera report's HTML render these and model::CameraSummary, and compute
// nothing of their own.

#include <string>
#include <vector>

#include <Eigen/Core>

#include "orthocal/camera/camera_calibration.h"

namespace orthocal::camera {

struct CameraFigures {
  int views_used = 0, views_excluded = 0;
  // Where the lens's axis meets the image (the gauge's principal point), and the pinhole there:
  // ∂pixel/∂u at u = 0, whose diagonal is (fx, fy).
  Eigen::Vector2d axis = Eigen::Vector2d::Zero();
  Eigen::Matrix2d at_axis = Eigen::Matrix2d::Zero();
  double fx() const { return at_axis(0, 0); }
  double fy() const { return at_axis(1, 1); }
  // Up to five views, the worst RMS first (ties in view order): indices into model.views.
  std::vector<int> worst_views;
  // Where the photometry's samples came from ("20 flats of every view", "the white gaps of every
  // view", ...); empty without photometry.
  std::string photometry_source;
};

CameraFigures FiguresOf(const CameraCalibration& c);

}  // namespace orthocal::camera
