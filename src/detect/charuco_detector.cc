#include "orthocal/detect/charuco_detector.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <optional>
#include <utility>

#include <opencv2/aruco/charuco.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>

#include "orthocal/target/aruco_dictionary.h"
#include "saddle_refinement.h"

namespace orthocal::detect {
namespace {

struct Markers {
  std::vector<std::vector<cv::Point2f>> corners;
  std::vector<int> ids;
};

// The board's markers OpenCV finds, each id once (an id seen twice, or not on the board, is
// left out).
Markers FindMarkers(const cv::Mat& gray8, const cv::Ptr<cv::aruco::Dictionary>& dictionary,
                    int markers_on_board) {
  Markers found;
  cv::aruco::detectMarkers(gray8, dictionary, found.corners, found.ids,
                           cv::aruco::DetectorParameters::create());
  std::map<int, int> seen;
  for (int id : found.ids) ++seen[id];
  Markers out;
  for (size_t k = 0; k < found.ids.size(); ++k) {
    const int id = found.ids[k];
    if (id < 0 || id >= markers_on_board || seen[id] != 1) continue;
    out.ids.push_back(id);
    out.corners.push_back(found.corners[k]);
  }
  return out;
}

// Where the markers found around inner corner (r, c) (OpenCV's frame: squares, y down; the
// corner at (c + 1, r + 1)) put it: the least-squares homography of the corners of the two
// markers beside it (a lens bends a larger patch away from any homography: pixels off over the
// 4 × 4 squares about it, through a fisheye), or of the one found beside it and those of the
// 4 × 4 squares. nullopt without a marker beside it.
std::optional<Eigen::Vector2d> PredictCorner(
    const target::BoardGeometry& board, const std::vector<const std::vector<cv::Point2f>*>& found,
    int r, int c) {
  const target::TargetSpec& spec = board.spec();
  const double inset = 0.5 * (1.0 - spec.marker / spec.square), m = spec.marker / spec.square;
  std::vector<cv::Point2f> local, image;
  const auto add = [&](int i, int j) {
    const int id = board.MarkerAt(i, j);
    if (id < 0 || !found[id]) return false;
    // Relative to the corner, in squares: top left, top right, bottom right, bottom left.
    const double x0 = i - (c + 1) + inset, y0 = j - (r + 1) + inset;
    const cv::Point2f b[4] = {{float(x0), float(y0)},
                              {float(x0 + m), float(y0)},
                              {float(x0 + m), float(y0 + m)},
                              {float(x0), float(y0 + m)}};
    for (int k = 0; k < 4; ++k) {
      local.push_back(b[k]);
      image.push_back((*found[id])[k]);
    }
    return true;
  };
  int beside = 0;
  for (int j = r; j <= r + 1; ++j) {
    for (int i = c; i <= c + 1; ++i) beside += add(i, j) ? 1 : 0;
  }
  if (beside == 1) {
    for (int j = r - 1; j <= r + 2; ++j) {
      for (int i = c - 1; i <= c + 2; ++i) {
        if (i < c || i > c + 1 || j < r || j > r + 1) add(i, j);
      }
    }
  }
  if (beside == 0 || local.size() < 8) return std::nullopt;
  const cv::Mat h = cv::findHomography(local, image, 0);
  if (h.empty()) return std::nullopt;
  const double w = h.at<double>(2, 2);
  if (!(std::abs(w) > 1e-12)) return std::nullopt;
  const Eigen::Vector2d p(h.at<double>(0, 2) / w, h.at<double>(1, 2) / w);
  if (!p.allFinite()) return std::nullopt;
  return p;
}

}  // namespace

ImageDetection DetectCharuco(const cv::Mat& image, const target::TargetSpec& spec) {
  cv::Mat gray8 = image;
  if (image.depth() == CV_16U) image.convertTo(gray8, CV_8U, 1.0 / 257.0);
  const target::BoardGeometry board(spec);
  const cv::Ptr<cv::aruco::Dictionary> dictionary =
      cv::aruco::getPredefinedDictionary(target::GetArucoDictionary(spec.dictionary).opencv_id);
  const int sx = spec.cols + 1, sy = spec.rows + 1;
  const Markers markers = FindMarkers(gray8, dictionary, static_cast<int>(board.markers().size()));
  internal::SaddleGrid grid;
  grid.rows = spec.rows;
  grid.cols = spec.cols;
  grid.at.assign(static_cast<size_t>(spec.rows) * spec.cols, std::nullopt);
  if (markers.ids.empty()) return ImageDetection();
  if (spec.detector == "opencv") {
    const cv::Ptr<cv::aruco::CharucoBoard> charuco = cv::aruco::CharucoBoard::create(
        sx, sy, static_cast<float>(spec.square), static_cast<float>(spec.marker), dictionary);
    std::vector<cv::Point2f> corners;
    std::vector<int> ids;
    cv::aruco::interpolateCornersCharuco(markers.corners, markers.ids, gray8, charuco, corners,
                                         ids);
    for (size_t k = 0; k < ids.size(); ++k) {
      if (ids[k] >= 0 && ids[k] < static_cast<int>(grid.at.size()))
        grid.at[ids[k]] = Eigen::Vector2d(corners[k].x, corners[k].y);
    }
    return internal::SaddleDetection(image, 0.5, false, board, std::move(grid));
  }
  std::vector<const std::vector<cv::Point2f>*> found(board.markers().size(), nullptr);
  for (size_t k = 0; k < markers.ids.size(); ++k) found[markers.ids[k]] = &markers.corners[k];
  for (int r = 0; r < spec.rows; ++r) {
    for (int c = 0; c < spec.cols; ++c)
      grid.at[static_cast<size_t>(r) * spec.cols + c] = PredictCorner(board, found, r, c);
  }
  // The white level is read halfway across the strip between a square's edge and its marker.
  const double white_depth = 0.25 * (1.0 - spec.marker / spec.square);
  return internal::SaddleDetection(image, white_depth, true, board, std::move(grid));
}

}  // namespace orthocal::detect
