#pragma once
// Detections at a simulated camera's truth, without rendering: every corner of the board at every
// level, its intensity that of a flat there and the dark frame's, with optional Gaussian noise on
// the pixels (seeded). For tests and benchmarks that need the detector out of the way.

#include <random>
#include <string>

#include "orthocal/detect/manifest_detection.h"
#include "orthocal/sim/ground_truth.h"
#include "orthocal/sim/scene.h"
#include "orthocal/target/board_geometry.h"

namespace orthocal {

inline detect::ManifestDetection TruthDetections(const sim::Scene& scene, double pixel_sigma = 0.0, unsigned seed = 1) {
  const sim::CameraTruth truth(scene);
  const target::BoardGeometry board(scene.target);
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0.0, 1.0);
  detect::ManifestDetection d;
  d.manifest = "truth";
  d.target = scene.target;
  for (double level : scene.levels) {
    detect::CaptureDetection c;
    c.image = "level_" + std::to_string(level);
    c.level = level;
    c.width = scene.camera.width;
    c.height = scene.camera.height;
    c.intensity_source = "flat";
    for (int id = scene.target.first_id; id < scene.target.first_id + scene.target.tag_count(); ++id) {
      for (int k = 0; k < 4; ++k) {
        const target::BoardCorner b = board.Corner(id, k);
        const auto z = truth.Forward(Eigen::Vector3d(b.x, b.y, level));
        if (!z) continue;
        detect::DetectedCorner dc;
        dc.tag_id = id, dc.corner = k, dc.board_x = b.x, dc.board_y = b.y;
        dc.pixel_x = z->x(), dc.pixel_y = z->y(), dc.intensity = z->z(), dc.refined = true;
        if (pixel_sigma > 0) {
          dc.pixel_x += pixel_sigma * noise(rng);
          dc.pixel_y += pixel_sigma * noise(rng);
        }
        dc.dark_intensity = truth.Response(0.0);
        c.detection.corners.push_back(dc);
      }
    }
    c.detection.tags_detected = scene.target.tag_count();
    d.captures.push_back(c);
  }
  return d;
}

}  // namespace orthocal
