#pragma once
// A camera model's photometry against the simulator's truth: the level recovered from the true
// intensity at random pixels of the covered frame and random levels across the calibrated range
// (not only the captured ones), relative to the true level. For tests and docs/calibration.md.

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include "orthocal/model/camera_model.h"
#include "orthocal/sim/ground_truth.h"
#include "orthocal/sim/scene.h"

namespace orthocal {

struct PhotometryTruthError {
  double rms = 0, p99 = 0, max = 0;  // relative level error
  int points = 0;
};

// `at_levels`: only at these levels (the captured ones, say) instead of across the range.
inline PhotometryTruthError PhotometryErrorAgainstTruth(const model::CameraModel& m,
                                                        const sim::Scene& scene, int points = 20000,
                                                        unsigned seed = 5,
                                                        const std::vector<double>& at_levels = {}) {
  const sim::CameraTruth truth(scene);
  const model::CoverageIndex coverage = model::CoverageIndex::OfViews(m.views);
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> px(0, m.width - 1), py(0, m.height - 1);
  std::uniform_real_distribution<double> level(m.photometry->level_min, m.photometry->level_max);
  std::vector<double> errors;
  while (static_cast<int>(errors.size()) < points) {
    const Eigen::Vector2d p(px(rng), py(rng));
    if (!coverage.Inside(p)) continue;
    const double l = at_levels.empty()
                         ? level(rng)
                         : at_levels[static_cast<size_t>(level(rng) * 1e6) % at_levels.size()];
    const double intensity = truth.Response(l * truth.Vignetting(p));
    errors.push_back(std::abs(m.Level(p, intensity) - l) / l);
  }
  PhotometryTruthError out;
  out.points = points;
  double sum = 0;
  for (double e : errors) sum += e * e;
  out.rms = std::sqrt(sum / points);
  std::sort(errors.begin(), errors.end());
  out.p99 = errors[static_cast<size_t>(0.99 * (points - 1))];
  out.max = errors.back();
  return out;
}

}  // namespace orthocal
