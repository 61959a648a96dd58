#pragma once
// calib.json (docs/formats.md, contract): the fitted maps, self-describing enough to evaluate in
// any language, and what a consumer (undistort, map) needs of them.
//
//   std::string text = calib::ToJson(calibration);         // write
//   calib::CalibrationModel m = calib::LoadCalibration(path);
//   m.Forward(Eigen::Vector3d(bx, by, level));               // pixel_x, pixel_y, intensity

#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "orthocal/calib/calibration.h"
#include "orthocal/core/polynomial_map.h"

namespace orthocal::calib {

std::string ToJson(const Calibration& calibration);

// One component of a map: its name, unit and polynomial (one output).
struct ModelComponent {
  std::string name, unit;
  PolynomialMap map;
  double loo_rms = 0;
};

struct CalibrationModel {
  std::string source;
  int width = 0, height = 0, bit_depth = 8;
  std::vector<double> levels;
  std::vector<ModelComponent> forward;  // pixel_x, pixel_y[, intensity]
  std::vector<ModelComponent> inverse;  // board_x, board_y[, level]
  std::vector<std::string> inverse_inputs;  // pixel_x, pixel_y[, intensity]
  Eigen::Matrix3d board_to_pixel = Eigen::Matrix3d::Identity();
  // The calibrated domain: the corners' board box and level range, and the range of the
  // intensities the inverse was fitted on.
  Eigen::Vector2d board_min = Eigen::Vector2d::Zero(), board_max = Eigen::Vector2d::Zero();
  double level_min = 0, level_max = 0;
  double intensity_min = 0, intensity_max = 0;
  std::string board_units = "m";

  bool has_intensity() const { return forward.size() > 2; }
  bool has_level_inverse() const { return inverse.size() > 2; }
  const ModelComponent* FindForward(const std::string& name) const { return FindByName(forward, name); }
  const ModelComponent* FindInverse(const std::string& name) const { return FindByName(inverse, name); }
  // (pixel_x, pixel_y, intensity) at (board_x, board_y, level); intensity 0 without one.
  Eigen::Vector3d Forward(const Eigen::Vector3d& x) const;
  // (board_x, board_y, level) at (pixel_x, pixel_y, intensity); level NaN without a level
  // inverse.
  Eigen::Vector3d Inverse(const Eigen::Vector3d& y) const;
  bool InBoardDomain(double board_x, double board_y, double margin = 0) const;
};

CalibrationModel ModelOf(const Calibration& calibration);
// Throws InputError naming the file and field for a file that is not a valid calib.json.
CalibrationModel LoadCalibration(const std::string& path);

}  // namespace orthocal::calib
