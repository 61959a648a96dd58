#pragma once
// Assembling the calibration lattice from detections: every corner of every capture and repeat
// becomes an observation x = (board x, board y, level) → z = (pixel x, pixel y, intensity).
// Repeats of a level are the paper's cycles r. Completeness is reported per level; a complete
// lattice observed equally often goes to the tensor basis (17), anything else to the general
// basis (PolynomialFit chooses by the same test).

#include <vector>

#include <Eigen/Core>

#include "orthocal/detect/manifest_detection.h"

namespace orthocal::plane {

struct LevelCompleteness {
  double level = 0;
  int captures = 0;
  std::vector<int> missing_tags;  // missing in at least one capture of this level
};

struct LatticeObservations {
  Eigen::MatrixXd x;         // n × 3: board_x, board_y, level
  Eigen::MatrixXd z;         // n × 3 with intensity, n × 2 without
  std::vector<int> capture;  // the capture of each row
  bool with_intensity = false;
  int dropped_without_intensity = 0;
  std::vector<LevelCompleteness> levels;  // ascending level
  bool complete = false;                  // a full lattice, every node observed equally often
};

// with_intensity: keep only corners whose intensity was sampled (from flats), and give z its
// third column. Throws InputError when nothing is left.
LatticeObservations AssembleLattice(const detect::ManifestDetection& detections,
                                    bool with_intensity);

}  // namespace orthocal::plane
