#pragma once
// Camera models of the simulator: pinhole K with Brown–Conrady (OpenCV's k1, k2, p1, p2, k3)
// distortion, Kannala–Brandt (equidistant fisheye, k1..k4), or a stereographic fisheye with the
// same radial polynomial. The fisheyes take rays up to max_angle from the axis, past 90°.
//
// Pixel convention (OpenCV's, orthocal's everywhere): (0, 0) is the centre of the top-left
// pixel; u grows to the right, v downwards. Camera frame: x right, y down, z forward.

#include <cmath>
#include <optional>
#include <string>

#include <Eigen/Core>

namespace orthocal::sim {

struct CameraModel {
  enum class Distortion { kNone, kBrownConrady, kKannalaBrandt, kStereographic };
  int width = 640, height = 480;
  double fx = 500, fy = 500, cx = 319.5, cy = 239.5;
  Distortion distortion = Distortion::kNone;
  double k1 = 0, k2 = 0, k3 = 0, k4 = 0, p1 = 0, p2 = 0;  // k4: the fisheyes only
  // The widest ray a fisheye takes, radians from the axis (just short of 90° by default).
  double max_angle = M_PI / 2 - 1e-6;

  bool fisheye() const {
    return distortion == Distortion::kKannalaBrandt || distortion == Distortion::kStereographic;
  }

  // Pixel of a point in the camera frame; nullopt behind the camera.
  std::optional<Eigen::Vector2d> Project(const Eigen::Vector3d& point) const;
  // A ray (any scale; z > 0 except for a fisheye's rays past 90°) through a pixel; nullopt where
  // the distortion cannot be inverted (beyond the radius where the model folds back, or past
  // max_angle) or the iteration does not converge.
  std::optional<Eigen::Vector3d> Unproject(const Eigen::Vector2d& pixel) const;
  // Throws InputError naming the field for a non-positive size or focal length, or non-finite
  // parameters.
  void Validate(const std::string& source) const;
};

}  // namespace orthocal::sim
