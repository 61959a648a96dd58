#pragma once
// Stage 1 of the aprilgrid detector: the tag search. libapriltag at several scales on an 8-bit
// view of the image, each tag's id checked against the board.

#include <vector>

#include <opencv2/core/mat.hpp>

#include "apriltag_runner.h"
#include "board_frame.h"
#include "orthocal/detect/board_detector.h"

namespace orthocal::detect::internal {

// The detection image: the image itself when 8-bit; a 16-bit image stretched between its 0.5th
// and 99.5th percentiles (for this step only: refinement works on the original values).
cv::Mat EightBitView(const cv::Mat& gray);

// Above this many pixels (16 Mpx) the search starts decimated, to bound its memory.
constexpr double kFullResolutionPixels = 16.0 * (1 << 20);
// `requested`, or for an image above kFullResolutionPixels ceil(sqrt(pixels / it)) up to 4: a
// 47 Mpx frame is searched at decimation 2, a 400 Mpx one at 4 (about 2 bytes a pixel in
// libapriltag instead of 10).
double MemoryBoundDecimate(const cv::Mat& view8, double requested);

// libapriltag at decimation `first_decimate` (at least MemoryBoundDecimate's), then 2 and 3 until
// every tag is found: full resolution keeps small tags, decimation finds tags in soft or noisy
// images (fisheye frames) that full resolution misses. Then, if tags are still missing, on the
// image with its dark parts thinned by a pixel, which separates a Kalibr grid's corner squares from
// the tags they touch (a board turned about 45°). Later passes only add ids not yet found. An id
// not on the board, or found twice in one pass, is rejected with its reason. Corners are returned
// in OpenCV's convention.
TagSet SearchTags(const BoardFrame& frame, const AprilTagRunner& apriltag, const cv::Mat& view8,
                  double first_decimate, std::vector<TagRejection>* rejections);

}  // namespace orthocal::detect::internal
