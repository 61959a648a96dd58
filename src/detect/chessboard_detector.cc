#include "orthocal/detect/chessboard_detector.h"

#include <algorithm>
#include <utility>

#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "chessboard_growth.h"
#include "saddle_refinement.h"

namespace orthocal::detect {
namespace {

// The board's inner corners as OpenCV finds them (or, with orthocal's detector, as grown from
// the part OpenCV finds), row by row; empty where it does not.
std::vector<cv::Point2f> FindGrid(const cv::Mat& image, const cv::Mat& gray8,
                                  const target::TargetSpec& spec) {
  std::vector<cv::Point2f> found;
  const cv::Size size(spec.cols, spec.rows);
  if (spec.detector == "classic") {
    // OpenCV's sample calibration program, step for step.
    const int flags =
        cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_FAST_CHECK | cv::CALIB_CB_NORMALIZE_IMAGE;
    if (!cv::findChessboardCorners(gray8, size, found, flags)) return {};
    cv::cornerSubPix(gray8, found, cv::Size(11, 11), cv::Size(-1, -1),
                     cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 30, 0.1));
    return found;
  }
  // ACCURACY upsamples for subpixel corners; EXHAUSTIVE tries harder before giving up.
  const int sb_flags = cv::CALIB_CB_EXHAUSTIVE | cv::CALIB_CB_ACCURACY;
  if (spec.detector == "sb") {
    internal::SeedOpenCvRandom();
    if (!cv::findChessboardCornersSB(gray8, size, found, sb_flags)) return {};
    return found;
  }
  // orthocal's: the quadrilateral search first (it is 20 times faster, and finds boards that
  // fill a fisheye's frame, where the other fails), without its fast check (which rejects
  // boards the search then finds); the sector-based search where it fails.
  if (cv::findChessboardCorners(gray8, size, found,
                                cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE)) {
    // The quadrilaterals' vertices are often pixels off where squares are large and blurred,
    // and the refinement's band is a few pixels wide: each is first brought to the crossing by
    // cornerSubPix over a window of 0.3 of its distance to the nearest neighbour in the grid
    // (camodocal: 118 of 3402 corners lost without it, 9 with it).
    for (int r = 0; r < spec.rows; ++r) {
      for (int c = 0; c < spec.cols; ++c) {
        const cv::Point2f p = found[r * spec.cols + c];
        double spacing = 1e9;
        for (const auto& [dr, dc] : {std::pair{0, 1}, {0, -1}, {1, 0}, {-1, 0}}) {
          if (r + dr < 0 || c + dc < 0 || r + dr >= spec.rows || c + dc >= spec.cols) continue;
          spacing = std::min(spacing, cv::norm(found[(r + dr) * spec.cols + c + dc] - p));
        }
        const int half = static_cast<int>(std::clamp(0.3 * spacing, 2.0, 30.0));
        std::vector<cv::Point2f> one = {p};
        cv::cornerSubPix(
            gray8, one, cv::Size(half, half), cv::Size(-1, -1),
            cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 30, 0.05));
        found[r * spec.cols + c] = one[0];
      }
    }
    return found;
  }
  found.clear();
  internal::SeedOpenCvRandom();
  if (cv::findChessboardCornersSB(gray8, size, found, sb_flags)) return found;
  // Neither finds the whole board (it bends too far through a fisheye): grown from the part the
  // sector-based search follows.
  return internal::GrowChessboard(image, gray8, spec);
}

}  // namespace

namespace internal {

ImageDetection SaddleDetection(const cv::Mat& image, double white_depth, bool refine,
                               const target::BoardGeometry& board, SaddleGrid grid) {
  ImageDetection out;
  std::vector<bool> refined(grid.at.size(), true);
  if (refine) {
    const double full_scale = image.depth() == CV_16U ? 65535.0 : 255.0;
    RefineSaddles(image, full_scale, white_depth, &grid, &refined);
    out.corners_dropped = CheckSaddles(image, full_scale, white_depth, &grid, &refined);
    // A corner that could not be refined cannot be checked either. Dropped with the others.
    for (size_t i = 0; i < grid.at.size(); ++i) {
      if (!grid.at[i] || refined[i]) continue;
      grid.at[i] = std::nullopt;
      ++out.corners_dropped;
    }
  }
  for (int i = 0; i < static_cast<int>(grid.at.size()); ++i) {
    if (!grid.at[i]) continue;
    const target::BoardCorner& b = board.corners()[i];
    DetectedCorner c;
    c.tag_id = b.tag_id;
    c.corner = 0;
    c.board_x = b.x;
    c.board_y = b.y;
    c.pixel_x = grid.at[i]->x();
    c.pixel_y = grid.at[i]->y();
    c.refined = refined[i];
    out.corners_refined += refined[i] ? 1 : 0;
    out.corners.push_back(c);
    out.tag_ids.push_back(b.tag_id);
  }
  out.tags_detected = static_cast<int>(out.tag_ids.size());
  return out;
}

}  // namespace internal

ImageDetection DetectChessboard(const cv::Mat& image, const target::TargetSpec& spec) {
  cv::Mat gray8 = image;
  if (image.depth() == CV_16U) image.convertTo(gray8, CV_8U, 1.0 / 257.0);
  const std::vector<cv::Point2f> found = FindGrid(image, gray8, spec);
  if (static_cast<int>(found.size()) != spec.rows * spec.cols) return ImageDetection();
  internal::SaddleGrid grid;
  grid.rows = spec.rows;
  grid.cols = spec.cols;
  for (const cv::Point2f& p : found) grid.at.emplace_back(Eigen::Vector2d(p.x, p.y));
  return internal::SaddleDetection(image, 0.5, spec.detector == "orthocal",
                                   target::BoardGeometry(spec), std::move(grid));
}

}  // namespace orthocal::detect
