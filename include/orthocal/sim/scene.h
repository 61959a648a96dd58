#pragma once
// A simulated capture set (docs/scene-format.md): target, camera, pose, illumination levels,
// vignetting, response, noise, blur, bit depth, flats. Or the paper's analytic sensor (18).

#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "orthocal/sim/camera_model.h"
#include "orthocal/target/target_spec.h"

namespace orthocal::sim {

struct Scene {
  std::string type = "camera";  // "camera" or "paper_sensor"
  target::TargetSpec target;
  CameraModel camera;
  // Pose: the board centre at (offset_x, offset_y, distance) in the camera frame, the board tilted
  // from a frontal view by rotation_deg (about the camera's x, then y, then z axis). A frontal
  // board appears upright: board x to the right, board y up. distance <= 0: the board fills about
  // 70 % of the image width.
  double distance = 0.0;
  Eigen::Vector3d rotation_deg = Eigen::Vector3d::Zero();
  Eigen::Vector2d offset = Eigen::Vector2d::Zero();

  std::vector<double> levels = {0.25, 0.5, 1.0};  // relative radiance of the target's white
  int repeats = 1;                                  // captures per level
  double black_reflectance = 0.05;                  // of the black ink, relative to white

  // Vignetting V = 1 + v2·ρ² + v4·ρ⁴ + v6·ρ⁶ (clamped to >= 0), ρ = distance from the centre over
  // the half-diagonal of the image. The centre defaults to the image centre.
  double v2 = 0.0, v4 = 0.0, v6 = 0.0;
  bool vignetting_center_set = false;
  Eigen::Vector2d vignetting_center = Eigen::Vector2d::Zero();

  // Response: DN = dark + gain · f(E), E = level · reflectance · V, clipped to [0, saturation];
  // f(E) = E^(1/gamma), or Σ_k c_k E^(k+1) for a polynomial response.
  std::string response = "gamma";
  double gamma = 1.0;
  std::vector<double> polynomial;
  double gain = 200.0;
  double dark = 8.0;
  double saturation = 255.0;

  double read_noise = 0.0;        // DN, standard deviation
  double electrons_per_dn = 0.0;  // shot noise: variance (DN − dark)/electrons_per_dn; 0 = none
  double blur_sigma = 0.0;        // px, Gaussian optical blur
  int bit_depth = 8;
  bool flats = true;
  bool dark_frame = true;
  // Brightness-dependent geometric shift: the image moves by shift·level px (the x3 coupling of
  // the paper's sensor).
  Eigen::Vector2d shift_per_level = Eigen::Vector2d::Zero();
  int supersample = 4;  // samples per pixel and axis for the area integral
  std::uint64_t seed = 1;

  // paper_sensor: noise standard deviation and cycles.
  double paper_sigma = 0.04;
  int paper_cycles = 1;
};

// Parses a scene file; relative paths in it (a target file) are relative to the file. Throws
// InputError naming the file and field for anything invalid.
Scene LoadScene(const std::string& path);
Scene ParseScene(const std::string& text, const std::string& source, const std::string& base_dir);

}  // namespace orthocal::sim
