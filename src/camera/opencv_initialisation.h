#pragma once
// The camera calibration's start: OpenCV's calibrateCamera (rational model) or cv::fisheye on a
// subsample of the corners, for the poses and the principal point. Private to the camera module.

#include <string>
#include <vector>

#include <Eigen/Core>

#include "lens_residuals.h"
#include "orthocal/camera/camera_calibration.h"

namespace orthocal::camera {

struct OpenCvStart {
  std::string model;  // "opencv-rational-8" or "opencv-fisheye-4"
  double rms = 0;     // OpenCV's own RMS on the subsample, px
  double fx = 0, fy = 0;
  Eigen::Vector2d principal_point = Eigen::Vector2d::Zero();
  std::vector<model::ViewPose> poses;  // one per view
  std::string note;                    // which models were tried, and why
};

// Throws InputError when every model tried fails.
OpenCvStart StartFromOpenCv(const std::vector<ViewCorners>& views, int width, int height,
                            Initialisation choice);

}  // namespace orthocal::camera
