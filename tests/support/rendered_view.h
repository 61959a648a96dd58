#pragma once
// One rendered image of a scene's board at level 1, as `orthocal simulate` renders it, with the
// scene's noise drawn from `noise_seed`: the detector tests' input.

#include <cstdint>

#include <opencv2/core/mat.hpp>

#include "orthocal/sim/ground_truth.h"
#include "orthocal/sim/scene.h"
#include "orthocal/sim/simulate.h"
#include "orthocal/target/board_geometry.h"

namespace orthocal::testing {

inline cv::Mat RenderBoardImage(const sim::Scene& scene, std::uint64_t noise_seed) {
  const sim::CameraTruth truth(scene);
  const target::BoardGeometry board(scene.target);
  return sim::ExposeImage(truth, sim::RenderReflectance(truth, board, 1.0, false), 1.0, noise_seed);
}

}  // namespace orthocal::testing
