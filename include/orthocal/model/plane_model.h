#pragma once
// The plane model: a calibration of one board pose, as calib.json version 1 holds it
// (docs/formats.md). What undistort, map and library users evaluate, without the detector.
//
//   forward  (board_x, board_y, level) → pixel_x, pixel_y[, intensity]
//   inverse  (pixel_x, pixel_y[, intensity]) → board_x, board_y[, level]
//
//   model::PlaneModel m = model::LoadPlaneCalibration("calib.json");
//   Eigen::Vector3d z = m.Forward(Eigen::Vector3d(0.2, 0.1, 1.0));   // pixel_x, pixel_y, intensity

#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "orthocal/core/polynomial_map.h"

namespace orthocal::model {

// The element of `items` (components) named `name`, or nullptr.
template <class T>
const T* FindByName(const std::vector<T>& items, const std::string& name) {
  for (const T& item : items) {
    if (item.name == name) return &item;
  }
  return nullptr;
}

// A component's residual statistics, over its own observations, in its unit.
struct ComponentStats {
  int observations = 0;
  double rms = 0, max = 0;
  double loo_rms = 0, loo_max = 0;  // leave-one-group-out (tags, or views for a camera)
  std::optional<double> noise_sigma;
  int outliers_excluded = 0;
};

// One component of a map: its name, unit and polynomial (one output).
struct ModelComponent {
  std::string name, unit;
  PolynomialMap map;
  double loo_rms = 0;
  // How it was fitted (written to calib.json; read back where present).
  std::vector<int> degrees;
  int board_total = -1;  // −1: a tensor set; else the total degree over the first two inputs
  std::string basis;     // "tensor" or "general"
  ComponentStats stats;
};

// An observation excluded from a fit.
struct Outlier {
  std::string component;
  std::string image;
  int tag_id = -1;  // −1 for a white-gap sample
  int corner = -1;
  double board_x = 0, board_y = 0, level = 0;
  double loo_residual = 0;  // in the component's unit
  double sigma = 0;         // the robust spread this residual was judged against
};

struct PlaneModel {
  std::string source;    // the file it was read from, or the manifest it was fitted to
  std::string manifest;  // the manifest it was fitted to
  int width = 0, height = 0, bit_depth = 8;
  std::vector<double> levels;
  std::string target_json;  // the target spec, as JSON text
  std::string intensity_source = "none";
  bool dark_used = false;
  double q = 0;
  int cycles = 0, corner_points = 0, observations = 0;
  bool complete = false;
  std::vector<ModelComponent> forward;      // pixel_x, pixel_y[, intensity]
  std::vector<ModelComponent> inverse;      // board_x, board_y[, level]
  std::vector<std::string> inverse_inputs;  // pixel_x, pixel_y[, intensity]
  Eigen::Matrix3d board_to_pixel = Eigen::Matrix3d::Identity();
  // The calibrated domain: the corners' board box and level range, and the range of the
  // intensities the inverse was fitted on.
  Eigen::Vector2d board_min = Eigen::Vector2d::Zero(), board_max = Eigen::Vector2d::Zero();
  double level_min = 0, level_max = 0;
  double intensity_min = 0, intensity_max = 0;
  std::string board_units = "m";
  std::vector<Outlier> outliers;

  bool has_intensity() const { return forward.size() > 2; }
  bool has_level_inverse() const { return inverse.size() > 2; }
  const ModelComponent* FindForward(const std::string& name) const {
    return FindByName(forward, name);
  }
  const ModelComponent* FindInverse(const std::string& name) const {
    return FindByName(inverse, name);
  }
  // (pixel_x, pixel_y, intensity) at (board_x, board_y, level); intensity 0 without one.
  Eigen::Vector3d Forward(const Eigen::Vector3d& x) const;
  // (board_x, board_y, level) at (pixel_x, pixel_y, intensity); level NaN without a level
  // inverse.
  Eigen::Vector3d Inverse(const Eigen::Vector3d& y) const;
  bool InBoardDomain(double board_x, double board_y, double margin = 0) const;
};

}  // namespace orthocal::model
