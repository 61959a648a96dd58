#pragma once
// A plane calibration against the simulator's truth over the whole board: for the calibration
// and degraded-input tests.

#include <algorithm>
#include <cmath>
#include <vector>

#include <Eigen/Core>

#include "orthocal/plane/plane_file.h"
#include "orthocal/sim/ground_truth.h"

namespace orthocal::plane {

struct Errors {
  double forward_rms = 0, round_trip_rms = 0, brightness_rms = 0, brightness_max = 0;
};

// Against the truth over the whole board (a dense grid inside the corners' box), at the given
// levels: the forward pixel error, the inverse round trip (true pixel → inverse → board → true
// pixel), and the level recovered from the true intensity, relative to the level.
inline Errors Measure(const model::PlaneModel& m, const sim::CameraTruth& truth,
                      const std::vector<double>& levels) {
  Errors e;
  int n = 0, nb = 0;
  double f2 = 0, r2 = 0, b2 = 0;
  for (double level : levels) {
    for (int j = 0; j <= 30; ++j) {
      for (int i = 0; i <= 30; ++i) {
        const Eigen::Vector2d b(m.board_min.x() + (m.board_max.x() - m.board_min.x()) * i / 30.0,
                                m.board_min.y() + (m.board_max.y() - m.board_min.y()) * j / 30.0);
        const auto z = truth.Forward(Eigen::Vector3d(b.x(), b.y(), level));
        if (!z) continue;
        const Eigen::Vector3d f = m.Forward(Eigen::Vector3d(b.x(), b.y(), level));
        f2 += (f.head(2) - z->head(2)).squaredNorm();
        const Eigen::Vector3d x = m.Inverse(*z);
        const auto back = truth.PixelOfBoard(x.head(2), level);
        r2 += back ? (*back - z->head(2)).squaredNorm() : 1e6;
        ++n;
        if (m.has_level_inverse()) {
          const double rel = (x[2] - level) / level;
          b2 += rel * rel;
          e.brightness_max = std::max(e.brightness_max, std::abs(rel));
          ++nb;
        }
      }
    }
  }
  e.forward_rms = std::sqrt(f2 / n);
  e.round_trip_rms = std::sqrt(r2 / n);
  e.brightness_rms = nb ? std::sqrt(b2 / nb) : 0;
  return e;
}

}  // namespace orthocal::plane
