#pragma once
// Chessboard targets. With "detector": "orthocal" (the default), OpenCV's quadrilateral search
// (its sector-based one where that fails) finds the grid on an 8-bit view of the image, and
// orthocal refines every inner corner on the image itself and drops those that do not check out
// against their neighbours (src/detect/saddle_refinement.h; docs/detection.md, "Chessboards").
// "sb" is findChessboardCornersSB alone, "classic" findChessboardCorners + cornerSubPix over
// 11 × 11 px as OpenCV's sample calibration does. Corners are numbered as OpenCV orders them,
// row by row.
//
// Corner (row, col) of the cols × rows inner corners becomes DetectedCorner{tag_id = row·cols +
// col, corner 0} at board (col, row)·square: each inner corner plays the part of a tag in the
// leave-out folds. A board seen rotated by 180° (OpenCV cannot tell on an even-by-odd board
// which way round it is) is numbered from the other end; per-capture poses absorb that.

#include <opencv2/core/mat.hpp>

#include "orthocal/detect/board_detector.h"
#include "orthocal/target/target_spec.h"

namespace orthocal::detect {

// `image`: 8- or 16-bit, one channel. An image without the whole board gives no corners.
ImageDetection DetectChessboard(const cv::Mat& image, const target::TargetSpec& spec);

}  // namespace orthocal::detect
