#pragma once
// ChArUco boards (target spec "type": "charuco"). OpenCV's ArUco detector (cv::aruco, Debian's
// OpenCV 4.6 contrib) finds the markers; with "detector": "orthocal" (the default) each inner
// corner is placed by the homography of the markers found around it (at least two of the eight
// in the 4 × 4 squares about it, one of them beside it), refined on the image itself as a
// chessboard's are (the white level read in the strip between a square's edge and its marker),
// and checked against its neighbours (src/detect/saddle_refinement.h; docs/detection.md,
// "ChArUco boards"). A partial board gives the corners its markers name. "opencv" is
// interpolateCornersCharuco (its local homographies and cornerSubPix), as OpenCV's samples do.
//
// Corner i (OpenCV's charuco id) becomes DetectedCorner{tag_id = i, corner 0} at its board
// point (board_geometry.h).

#include <opencv2/core/mat.hpp>

#include "orthocal/detect/board_detector.h"
#include "orthocal/target/target_spec.h"

namespace orthocal::detect {

// `image`: 8- or 16-bit, one channel.
ImageDetection DetectCharuco(const cv::Mat& image, const target::TargetSpec& spec);

}  // namespace orthocal::detect
