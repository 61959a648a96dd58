#pragma once
// Rendering a simulated capture set as a real camera would produce it, in physical order:
//
//  1. area integration: each pixel averages the board's radiance over supersample² points of its
//     area (pixel (u, v) covers [u − ½, u + ½] × [v − ½, v + ½]), one per sub-cell at a
//     deterministic jittered position (stratified sampling: unbiased, where a regular grid would
//     snap edges to 1/supersample px), traced through the lens model onto the board;
//  2. optical blur: a Gaussian of blur_sigma px on the linear radiance;
//  3. vignetting: × V(pixel);
//  4. response: DN = dark + gain · f(E), clipped at saturation;
//  5. noise: read noise and shot noise, from the scene's seed and the image's index;
//  6. quantisation: rounded to 8 or 16 bits.
//
// The same scene and seed give byte-identical images.

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "orthocal/sim/ground_truth.h"
#include "orthocal/sim/scene.h"
#include "orthocal/target/board_geometry.h"

namespace orthocal::sim {

// The board's mean reflectance over each pixel (1 white, black_reflectance black; 0 where the
// pixel sees past the board plane or the lens model), as CV_64F; `flat` renders a uniform white
// field instead of the target.
cv::Mat RenderReflectance(const CameraTruth& truth, const target::BoardGeometry& board,
                          double level, bool flat);
// Steps 2–6 on a reflectance image at `level`: the 8- or 16-bit image.
cv::Mat ExposeImage(const CameraTruth& truth, const cv::Mat& reflectance, double level,
                    std::uint64_t noise_seed);

struct SimulationOutput {
  std::string manifest;  // path of manifest.json ("" for the paper sensor)
  std::string truth;     // path of truth.json
  std::vector<std::string> files;
  int captures = 0;
  int flats = 0;
  int points = 0;  // lattice points in the truth
};

// Writes the capture set into `directory`: images, manifest.json (the contract format) and
// truth.json; for the paper sensor, observations.csv and truth.json. Every file is written
// atomically. `progress` (may be empty) is called after each image with (done, total).
SimulationOutput Simulate(const Scene& scene, const std::string& directory,
                          const std::function<void(int, int)>& progress = {});

// The truth's corners as a corners CSV (docs/formats.md), without rendering: every tag whose four
// corners lie inside the frame (2 px in), at every view and level, each pixel coordinate with
// Gaussian noise of `sigma` px drawn from the scene's seed. Columns image, pose, level, tag_id,
// corner, board_x, board_y, board_z, pixel_x, pixel_y; images named as Simulate names them.
// Writes DIR/corners.csv atomically and returns its path. For measuring a calibration against
// the truth apart from the detector.
std::string SimulateCorners(const Scene& scene, const std::string& directory, double sigma);

}  // namespace orthocal::sim
