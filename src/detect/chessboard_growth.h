#pragma once
// A chessboard that OpenCV's detectors do not find whole (internal to orthocal::detect): grown
// from the part of it that OpenCV's sector-based search follows, a row or column at a time.

#include <vector>

#include <opencv2/core/mat.hpp>

#include "orthocal/target/target_spec.h"

namespace orthocal::detect::internal {

// findChessboardCornersSB with CALIB_CB_LARGER from a 4 × 3 seed (its random search seeded, so
// that the same image gives the same grid) gives the grid it can follow. Each side of it is then
// extended by one line at a time: every new corner extrapolated by the quadratic through the
// three before it on its row or column (the lens's bend), brought to the crossing by cornerSubPix
// and refined (saddle_refinement.h); a line is taken when three quarters of its corners refine,
// which a line beyond the board's edge (no crossing there) does not. The board's inner corners
// row by row (as FindGrid gives them, OpenCV's handedness), or empty unless the grid grows to the
// board's cols × rows.
std::vector<cv::Point2f> GrowChessboard(const cv::Mat& image, const cv::Mat& gray8,
                                        const target::TargetSpec& spec);

// Seeds OpenCV's random number generator of this thread, as the sector-based search draws from
// it: its result on an image then does not depend on which thread ran what before.
void SeedOpenCvRandom();

}  // namespace orthocal::detect::internal
