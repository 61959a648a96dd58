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

//
// A scene with many views gives every view's captures, with the view's index as their pose, and
// only the tags whose four corners fall inside the frame (as a detector finds them).
inline detect::ManifestDetection TruthDetections(const sim::Scene& scene, double pixel_sigma = 0.0,
                                                 unsigned seed = 1) {
  const target::BoardGeometry board(scene.target);
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0.0, 1.0);
  detect::ManifestDetection d;
  d.manifest = "truth";
  d.target = scene.target;
  const bool many = !scene.views.empty();
  d.multi_pose = scene.views.size() > 1;
  for (int view = 0; view < (many ? static_cast<int>(scene.views.size()) : 1); ++view) {
    const sim::CameraTruth truth(sim::SceneForView(scene, view));
    for (double level : scene.levels) {
      detect::CaptureDetection c;
      c.image = (many ? "view_" + std::to_string(view) + "_" : std::string()) + "level_" +
                std::to_string(level);
      c.level = level;
      if (many) c.pose = std::to_string(view);
      c.width = scene.camera.width;
      c.height = scene.camera.height;
      c.intensity_source = "flat";
      for (int id = scene.target.first_id; id < scene.target.first_id + scene.target.tag_count();
           ++id) {
        if (many) {
          bool in_frame = true;
          for (int k = 0; k < 4; ++k) {
            const target::BoardCorner b = board.Corner(id, k);
            const auto z = truth.Forward(Eigen::Vector3d(b.x, b.y, level));
            in_frame = in_frame && z && z->x() >= 2 && z->y() >= 2 &&
                       z->x() <= scene.camera.width - 3 && z->y() <= scene.camera.height - 3;
          }
          if (!in_frame) continue;
        }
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
  }
  return d;
}

}  // namespace orthocal
