#pragma once
// A simulated capture set (docs/scene-format.md): target, camera, pose, illumination levels,
// vignetting, response, noise, blur, bit depth, flats. Or the paper's analytic sensor (18).

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "orthocal/sim/camera_model.h"
#include "orthocal/target/target_spec.h"

namespace orthocal::sim {

// One board pose: the board centre at (offset_x, offset_y, distance) in the camera frame, the board
// tilted from a frontal view by rotation_deg (about the camera's x, then y, then z axis).
struct ScenePose {
  double distance = 0.0;
  Eigen::Vector3d rotation_deg = Eigen::Vector3d::Zero();
  Eigen::Vector2d offset = Eigen::Vector2d::Zero();
};

// Poses drawn at random (seeded): `count` views, the board centre aimed at cells of a 5 × 5 grid
// over the frame in turn (its corners included), its centre at a range (distance from the camera)
// in [distance_min, distance_max],
// tilted by up to max_tilt_deg in a random direction and turned by up to max_roll_deg in the image
// plane; each pose is pulled towards the centre until the fraction `in_view` of the tag corners
// (all of them by default) lies `margin_px` inside the frame. A cell on the frame's border aims at
// the border itself, so that the views reach the edges and corners of the frame; with in_view
// below 1 the boards there are partly out of view, as a user covers the corners of a frame. No
// board is seen more than 70° from its normal.
struct PoseGenerator {
  int count = 0;
  double distance_min = 0, distance_max = 0;
  double max_tilt_deg = 45, max_roll_deg = 15;
  double margin_px = 8;
  double in_view = 1.0;
  std::uint64_t seed = 1;
  // The tilt is from a board facing the camera along its line of sight to the board's centre
  // (what reaches the edge of a wide fisheye's field), not along the optical axis.
  bool face_line_of_sight = false;
};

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
  // A camera of a rig: the poses above are the board's in the rig's reference frame, and this
  // camera sees p_camera = rig_rotation · p_reference + rig_translation (identity: the reference
  // camera itself). Not in the scene file yet; set by the rig tests.
  Eigen::Matrix3d rig_rotation = Eigen::Matrix3d::Identity();
  Eigen::Vector3d rig_translation = Eigen::Vector3d::Zero();
  // Many views ("poses" or "pose_generator"): every level and repeat is captured from each. Empty:
  // the single pose above.
  std::vector<ScenePose> views;
  PoseGenerator generator;  // as parsed (views holds what it drew)

  std::vector<double> levels = {0.25, 0.5, 1.0};  // relative radiance of the target's white
  int repeats = 1;                                // captures per level
  double black_reflectance = 0.05;                // of the black ink, relative to white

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

// The scene seen from view i alone (its pose in distance, rotation_deg, offset; views cleared).
Scene SceneForView(const Scene& scene, int view);

// The views a PoseGenerator draws for this scene's camera and target (deterministic in its
// seed). Throws InputError naming `where` when a board at the given distances cannot fit in the
// frame.
std::vector<ScenePose> GeneratePoses(const Scene& scene, const std::string& where);

// Parses a scene file; relative paths in it (a target file) are relative to the file. Throws
// InputError naming the file and field for anything invalid.
Scene LoadScene(const std::string& path);
Scene ParseScene(const std::string& text, const std::string& source, const std::string& base_dir);

}  // namespace orthocal::sim
