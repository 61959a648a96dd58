// The chessboard's corner check (saddle_refinement.h, CheckSaddles): each corner against the
// grid's row and column through it.

#include <algorithm>
#include <cmath>

#include "orthocal/core/robust_statistics.h"
#include "saddle_refinement.h"

namespace orthocal::detect::internal {
namespace {

// Where the grid's line through corner (r, c) (a row with `along_row`, else a column) puts it:
// the Lagrange polynomial through the up to four nearest other corners on it, at least three,
// evaluated at the corner. `gain`: the root sum of squares of its weights, what the corners'
// own noise is multiplied by in the prediction (0.97 between two on each side, 4.4 for three on
// one side).
std::optional<Eigen::Vector2d> AlongLine(const SaddleGrid& grid, int r, int c, bool along_row,
                                         double* gain) {
  const int n = along_row ? grid.cols : grid.rows, at = along_row ? c : r;
  std::vector<int> use;
  for (int d = 1; d < n && use.size() < 4; ++d) {
    for (int k : {at - d, at + d}) {
      if (k < 0 || k >= n || use.size() >= 4) continue;
      if (along_row ? grid(r, k).has_value() : grid(k, c).has_value()) use.push_back(k);
    }
  }
  if (use.size() < 3) return std::nullopt;
  Eigen::Vector2d p = Eigen::Vector2d::Zero();
  double sum2 = 0;
  for (int i : use) {
    double w = 1;
    for (int j : use) {
      if (j != i) w *= static_cast<double>(at - j) / (i - j);
    }
    p += w * (along_row ? *grid(r, i) : *grid(i, c));
    sum2 += w * w;
  }
  *gain = std::sqrt(sum2);
  return p;
}

// How well the grid's lines predict their own corners: per row and per column, the median of
// each corner's distance from its line's prediction (large where big squares bend steeply
// through a fisheye, and a cubic over four of them is pixels off).
struct LineScales {
  std::vector<double> row, col;
};

LineScales MeasureLines(const SaddleGrid& grid) {
  LineScales out;
  out.row.assign(grid.rows, 0.0);
  out.col.assign(grid.cols, 0.0);
  for (bool row : {true, false}) {
    const int lines = row ? grid.rows : grid.cols, along = row ? grid.cols : grid.rows;
    for (int l = 0; l < lines; ++l) {
      std::vector<double> e;
      for (int k = 0; k < along; ++k) {
        const int r = row ? l : k, c = row ? k : l;
        double gain = 1;
        if (!grid(r, c)) continue;
        if (const auto p = AlongLine(grid, r, c, row, &gain))
          e.push_back((*grid(r, c) - *p).norm() / std::max(1.0, gain));
      }
      (row ? out.row : out.col)[l] = e.empty() ? 0.0 : UpperMedian(e);
    }
  }
  return out;
}

// How far corner `x` is from where the grid's row and column through it put it, in units of
// each prediction's limit (the corners' noise, 0.35 px or 2 % of a square, or 3 times the line's
// own scale, through the prediction's gain): the smaller of the two (a wrong neighbour moves
// only its own line's prediction), or half the better-placed line's where that one interpolates
// (so that a corner on the board's edge, whose other line extrapolates, is held to it). Above 1
// is off. `predicted`: the better line's place.
double OffTheGrid(const SaddleGrid& grid, const LineScales& scales, int r, int c,
                  const Eigen::Vector2d& x, Eigen::Vector2d* predicted) {
  double least = 0, best_gain = 1e9, best_score = 0;
  int lines = 0;
  for (bool row : {true, false}) {
    double gain = 1;
    const auto p = AlongLine(grid, r, c, row, &gain);
    if (!p) continue;
    const int other = row ? (c > 0 ? c - 1 : c + 1) : (r > 0 ? r - 1 : r + 1);
    const auto& next = row ? grid(r, other) : grid(other, c);
    const double square = next ? (*next - *p).norm() : 0.0;
    const double scale = row ? scales.row[r] : scales.col[c];
    const double limit = std::max({0.35, 0.02 * square, 3.0 * scale}) * std::max(1.0, gain);
    const double score = (x - *p).norm() / limit;
    least = lines == 0 ? score : std::min(least, score);
    ++lines;
    if (gain < best_gain) {
      best_gain = gain;
      best_score = score;
      *predicted = *p;
    }
  }
  if (lines == 0) return 0.0;
  return std::max(least, best_gain < 1.5 ? 0.5 * best_score : 0.0);
}

}  // namespace

int CheckSaddles(const cv::Mat& gray, double full_scale, double white_depth, SaddleGrid* grid,
                 std::vector<bool>* refined) {
  // The worst corner first, each at most once: a wrong corner moves its neighbours' predictions
  // less than its own, so it is dealt with before they are judged by it.
  std::vector<bool> handled(grid->at.size(), false);
  int dropped = 0;
  for (;;) {
    const LineScales scales = MeasureLines(*grid);
    int worst = -1;
    double worst_score = 1.0;
    Eigen::Vector2d predicted, p;
    for (int r = 0; r < grid->rows; ++r) {
      for (int c = 0; c < grid->cols; ++c) {
        const int i = r * grid->cols + c;
        if (!grid->at[i] || handled[i]) continue;
        const double score = OffTheGrid(*grid, scales, r, c, *grid->at[i], &p);
        if (score > worst_score) worst = i, worst_score = score, predicted = p;
      }
    }
    if (worst < 0) break;
    handled[worst] = true;
    const int r = worst / grid->cols, c = worst % grid->cols;
    SaddleGrid moved = *grid;
    moved.at[worst] = predicted;
    const auto again = RefineSaddle(gray, full_scale, moved, r, c, white_depth);
    if (again && OffTheGrid(*grid, scales, r, c, *again, &p) <= 1.0) {
      grid->at[worst] = *again;
      (*refined)[worst] = true;
    } else {
      grid->at[worst] = std::nullopt;
      (*refined)[worst] = false;
      ++dropped;
    }
  }
  return dropped;
}

}  // namespace orthocal::detect::internal
