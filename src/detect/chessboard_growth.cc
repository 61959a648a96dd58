#include "chessboard_growth.h"

#include <algorithm>
#include <cmath>
#include <optional>

#include <Eigen/Core>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "saddle_refinement.h"

namespace orthocal::detect::internal {
namespace {

using Grid = std::vector<std::vector<Eigen::Vector2d>>;  // [row][col], every corner known

SaddleGrid ToSaddleGrid(const Grid& g) {
  SaddleGrid s;
  s.rows = static_cast<int>(g.size());
  s.cols = static_cast<int>(g.front().size());
  for (const auto& row : g) {
    for (const Eigen::Vector2d& p : row) s.at.emplace_back(p);
  }
  return s;
}

Grid Transposed(const Grid& g) {
  Grid t(g.front().size(), std::vector<Eigen::Vector2d>(g.size()));
  for (size_t r = 0; r < g.size(); ++r) {
    for (size_t c = 0; c < g[r].size(); ++c) t[c][r] = g[r][c];
  }
  return t;
}

// The grid with one more row at its end (the side to grow turned to be the last row first):
// each new corner from the quadratic through the three before it in its column, then brought to
// the crossing. nullopt when fewer than three quarters of the new corners refine.
std::optional<Grid> GrowLastRow(const cv::Mat& image, const cv::Mat& gray8, double full_scale,
                                const Grid& g) {
  const size_t rows = g.size(), cols = g.front().size();
  if (rows < 3) return std::nullopt;
  Grid grown = g;
  std::vector<Eigen::Vector2d> line(cols);
  for (size_t c = 0; c < cols; ++c) {
    const Eigen::Vector2d &a = g[rows - 1][c], &b = g[rows - 2][c], &d = g[rows - 3][c];
    Eigen::Vector2d p = 3.0 * a - 3.0 * b + d;
    const double spacing = (a - b).norm();
    if (!(p.x() >= 0 && p.y() >= 0 && p.x() <= image.cols - 1 && p.y() <= image.rows - 1))
      return std::nullopt;
    std::vector<cv::Point2f> one = {
        cv::Point2f(static_cast<float>(p.x()), static_cast<float>(p.y()))};
    const int half = static_cast<int>(std::clamp(0.3 * spacing, 2.0, 30.0));
    cv::cornerSubPix(gray8, one, cv::Size(half, half), cv::Size(-1, -1),
                     cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 30, 0.05));
    line[c] = Eigen::Vector2d(one[0].x, one[0].y);
  }
  grown.push_back(line);
  const SaddleGrid s = ToSaddleGrid(grown);
  size_t refined = 0;
  for (size_t c = 0; c < cols; ++c) {
    if (const auto x =
            RefineSaddle(image, full_scale, s, static_cast<int>(rows), static_cast<int>(c), 0.5)) {
      grown[rows][c] = *x;
      ++refined;
    }
  }
  if (3 * refined < cols || refined < 2) return std::nullopt;
  return grown;
}

// The grid turned so that `side` (0 last row, 1 first row, 2 last column, 3 first column) is its
// last row, and back.
Grid Turn(const Grid& g, int side) {
  switch (side) {
    case 1:
      return Grid(g.rbegin(), g.rend());
    case 2:
      return Transposed(g);
    case 3: {
      Grid t = Transposed(g);
      return Grid(t.rbegin(), t.rend());
    }
    default:
      return g;
  }
}
Grid TurnBack(const Grid& g, int side) {
  // Reversing the rows and transposing are each their own inverse; only side 3 composes them.
  if (side != 3) return Turn(g, side);
  return Transposed(Grid(g.rbegin(), g.rend()));
}

}  // namespace

void SeedOpenCvRandom() { cv::theRNG().state = 0x6f7274686f63616cULL; }

std::vector<cv::Point2f> GrowChessboard(const cv::Mat& image, const cv::Mat& gray8,
                                        const target::TargetSpec& spec) {
  std::vector<cv::Point2f> seed;
  cv::Mat meta;
  SeedOpenCvRandom();
  const int flags = cv::CALIB_CB_LARGER | cv::CALIB_CB_ACCURACY;
  if (!cv::findChessboardCornersSB(gray8, cv::Size(4, 3), seed, flags, meta)) return {};
  if (meta.empty() || static_cast<int>(seed.size()) != meta.rows * meta.cols) return {};
  Grid g(meta.rows, std::vector<Eigen::Vector2d>(meta.cols));
  for (int r = 0; r < meta.rows; ++r) {
    for (int c = 0; c < meta.cols; ++c) {
      const cv::Point2f& p = seed[r * meta.cols + c];
      g[r][c] = Eigen::Vector2d(p.x, p.y);
    }
  }
  const int small = std::min(spec.rows, spec.cols), large = std::max(spec.rows, spec.cols);
  const auto fits = [&](size_t rows, size_t cols) {
    return static_cast<int>(std::min(rows, cols)) <= small &&
           static_cast<int>(std::max(rows, cols)) <= large;
  };
  if (!fits(g.size(), g.front().size())) return {};
  const double full_scale = image.depth() == CV_16U ? 65535.0 : 255.0;
  for (bool grew = true; grew;) {
    grew = false;
    for (int side = 0; side < 4; ++side) {
      const size_t rows = g.size() + (side < 2 ? 1 : 0),
                   cols = g.front().size() + (side < 2 ? 0 : 1);
      if (!fits(rows, cols)) continue;
      if (const auto grown = GrowLastRow(image, gray8, full_scale, Turn(g, side))) {
        g = TurnBack(*grown, side);
        grew = true;
      }
    }
  }
  if (static_cast<int>(g.size()) == spec.cols && static_cast<int>(g.front().size()) == spec.rows &&
      spec.rows != spec.cols)
    g = Transposed(g);
  if (static_cast<int>(g.size()) != spec.rows || static_cast<int>(g.front().size()) != spec.cols)
    return {};
  // OpenCV's handedness: along a row, then down a column, turning as its own grids do.
  const Eigen::Vector2d along = g[0][1] - g[0][0], down = g[1][0] - g[0][0];
  if (along.x() * down.y() - along.y() * down.x() < 0) {
    for (auto& row : g) std::reverse(row.begin(), row.end());
  }
  std::vector<cv::Point2f> out;
  for (const auto& row : g) {
    for (const Eigen::Vector2d& p : row)
      out.emplace_back(static_cast<float>(p.x()), static_cast<float>(p.y()));
  }
  return out;
}

}  // namespace orthocal::detect::internal
