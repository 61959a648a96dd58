#pragma once
// The classical camera models, one list for every part of orthocal that names one: OpenCV's
// calibrations in compare and the camera calibration's start (camera/opencv_camera.h), and the
// exports fitted to orthocal's projection (interop/camera_export.h). The coefficients are in
// OpenCV's order:
//  kRadtan4     k1 k2 p1 p2                   (Kalibr's pinhole-radtan)
//  kBrown5      k1 k2 p1 p2 k3                (OpenCV's default, ROS's plumb_bob, mrcal's OPENCV5)
//  kRational8   k1 k2 p1 p2 k3 k4 k5 k6       (CALIB_RATIONAL_MODEL, mrcal's LENSMODEL_OPENCV8)
//  kThinPrism12 k1 … k6, s1 s2 s3 s4          (CALIB_THIN_PRISM_MODEL with the rational terms)
//  kFisheye4    k1 k2 k3 k4 of cv::fisheye    (Kannala–Brandt; Kalibr's pinhole-equi)

#include <optional>
#include <string>

namespace orthocal::model {

enum class ClassicalModel { kRadtan4, kBrown5, kRational8, kThinPrism12, kFisheye4 };

// "opencv-radtan-4", "opencv-5", "opencv-rational-8", "opencv-thinprism-12", "opencv-fisheye-4".
std::string ClassicalModelName(ClassicalModel model);
// The inverse of ClassicalModelName; nullopt for another name.
std::optional<ClassicalModel> ClassicalModelFromName(const std::string& name);

}  // namespace orthocal::model
