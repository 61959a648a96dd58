#pragma once
// A simulated stereo pair of EuRoC's kind, for the rig's tests: the reference camera's scene, the
// second camera's (its own intrinsics, seeing the same board poses through the rig's
// extrinsics), and those extrinsics (the truth).

#include <cmath>
#include <string>

#include <Eigen/Geometry>

#include "orthocal/model/camera_model.h"
#include "orthocal/sim/scene.h"

namespace orthocal {

// Two wide lenses of EuRoC's kind, 30 moments, a 6 × 6 Kalibr grid.
inline sim::Scene RigReference(int moments, int seed) {
  return sim::ParseScene(R"({"type": "camera",
    "target": {"type": "aprilgrid", "family": "tag36h11", "rows": 6, "cols": 6, "tag_size": 0.088,
               "tag_spacing": 0.3, "border_bits": 2, "corner_squares": true},
    "camera": {"width": 752, "height": 480, "fx": 458.7, "fy": 457.3, "cx": 367.2, "cy": 248.4,
               "model": "brown_conrady", "k1": -0.28, "k2": 0.073, "p1": 0.0002, "p2": 0.00002},
    "pose_generator": {"count": )" +
                             std::to_string(moments) +
                             R"(, "distance": [0.9, 1.6], "max_tilt_deg": 40, "max_roll_deg": 12,
                       "margin_px": 8, "in_view": 0.8, "seed": )" +
                             std::to_string(seed) + R"(},
    "levels": [1.0]})",
                         "rig", ".");
}

// The second camera: its own intrinsics, 0.110 m to the right of the first and turned 1° (mostly
// about y, as EuRoC's cam1 is).
inline sim::Scene RigSecond(const sim::Scene& reference, const model::ViewPose& extrinsics) {
  sim::Scene s = reference;
  s.camera.fx = 457.6, s.camera.fy = 456.1, s.camera.cx = 379.9, s.camera.cy = 255.2;
  s.camera.k1 = -0.283, s.camera.k2 = 0.074, s.camera.p1 = -0.0001, s.camera.p2 = -0.00004;
  s.rig_rotation = extrinsics.RotationMatrix();
  s.rig_translation = extrinsics.translation;
  return s;
}

inline model::ViewPose RigTruth() {
  model::ViewPose e;
  const Eigen::Vector3d axis = Eigen::Vector3d(0.25, 0.95, 0.18).normalized();
  e.rotation = axis * (1.0 * M_PI / 180);
  e.translation = -(e.RotationMatrix() * Eigen::Vector3d(0.110, -0.0004, 0.0006));
  return e;
}

}  // namespace orthocal
