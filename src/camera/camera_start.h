#pragma once
// The camera calibration's start: the views screened for a pose each, then their poses and the
// gauge's principal point from OpenCV (or the caller's), and the lens shape to start from.
// Private to the camera module.

#include <optional>
#include <string>
#include <vector>

#include "alternation.h"
#include "lens_problem.h"
#include "orthocal/camera/camera_calibration.h"

namespace orthocal::camera {

// Marks the views that cannot give a pose (fewer than kMinViewCorners corners, or all on one
// line) excluded, with a note each in *notes, and returns the indices of the others. Throws
// InputError for a board point off the plane (board_z ≠ 0) and for fewer than 2 usable views.
std::vector<int> ScreenViews(std::vector<BoardView>* views, const std::string& manifest,
                             std::vector<std::string>* notes);

struct CameraStart {
  std::vector<model::ViewPose> poses;  // one per view; excluded views keep the identity
  Gauge gauge;                         // at the top level, with the start's principal point
  LensShape shape;                     // the core and degrees to start from
  int max_level_degree = 0;            // what the levels support (2 at most)
  std::string initialisation;          // "given", or OpenCV's model
  double initial_rms = 0;              // OpenCV's own RMS, px (0 when given)
  std::string note;                    // which OpenCV models were tried and why; empty if given
  double ms = 0;
};

// The start of `usable` views of width × height px at `levels` (ascending): options.start_poses
// and options.start_principal_point, or OpenCV's (camera/opencv_initialisation.h). Sets the
// views' poses. The core is the equidistant one when OpenCV's fisheye model won or a ray reaches
// kPinholeStartAngle, unless options.core says. Throws InputError when OpenCV fails, for start
// poses of the wrong count, for a level degree the levels cannot support, and for explicit
// degrees with more terms than a quarter of the corners.
CameraStart StartCamera(std::vector<BoardView>* views, const std::vector<int>& usable, int width,
                        int height, const std::vector<double>& levels,
                        const CameraCalibrationOptions& options, const Progress& say);

}  // namespace orthocal::camera
