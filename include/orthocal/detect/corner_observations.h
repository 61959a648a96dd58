#pragma once
// The one path from detections to the fits: every detected corner of every capture as an
// observation x = (board point, level) → z = (pixel, intensity), with where it came from. The
// plane calibration, the camera calibration, compare and the lattice summary all read these.

#include <optional>
#include <string>
#include <vector>

#include "orthocal/detect/manifest_detection.h"

namespace orthocal::detect {

struct CornerObservation {
  int capture = 0;  // index into ManifestDetection::captures
  int view = 0;     // index into ViewIds(): the pose it was seen from
  int tag = 0, corner = 0;
  double board_x = 0, board_y = 0, board_z = 0;  // board units; board_z is 0 on a flat target
  double level = 1.0;
  double pixel_x = 0, pixel_y = 0;  // OpenCV's convention
  std::optional<double> intensity;  // DN in the flat of its level, where sampled
  std::optional<double> dark;       // DN in the dark frame
};

// The distinct pose ids of the captures, in order of first appearance ({""} without poses).
std::vector<std::string> ViewIds(const detect::ManifestDetection& detections);

// Every corner, captures in order and each capture's corners in its order.
std::vector<CornerObservation> CornerObservations(const detect::ManifestDetection& detections);

}  // namespace orthocal::detect
