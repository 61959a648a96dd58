#pragma once
// The chessboard's corners (internal to orthocal::detect): each inner corner refined on the
// image's own pixels, and checked against its neighbours.
//
// An inner corner is where two edges cross, and each edge changes polarity there: on one side
// of the corner black lies left of it, on the other right. Each edge is fitted as the aprilgrid's
// are (corner_refinement.h): every ramp pixel's probit of the black fraction it sees is linear in
// its distance across the edge, the edge a quadratic along it, over most of a square each side of
// the corner, and the shift towards white that blur and a nonlinear response give every edge
// cancels between the two polarities. The black and white levels come from the four squares
// around the corner, each half-edge its own pair, so vignetting across the board does not bias
// it. The corner is where the two curves meet. No interpolation of the image is involved.
//
// The map from board to image near a corner is the homography of the grid's corners around it;
// each edge's bend is the parabola through the grid's corners on its line.

#include <optional>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core/mat.hpp>

#include "orthocal/detect/board_detector.h"
#include "orthocal/target/board_geometry.h"

namespace orthocal::detect::internal {

// The inner corners of a chessboard in one image, rows × cols in OpenCV's order (row by row);
// corner (r, c) is at board (c, r) in squares. A corner not (or no longer) found is nullopt.
struct SaddleGrid {
  int rows = 0, cols = 0;
  std::vector<std::optional<Eigen::Vector2d>> at;
  const std::optional<Eigen::Vector2d>& operator()(int r, int c) const { return at[r * cols + c]; }
};

// Corner (r, c) refined from where the grid puts it. `white_depth`: how far into a white square
// (in squares, from the edge) its level is read: 0.5 for a chessboard's centre, less where a
// ChArUco marker sits in it. nullopt where the squares are under 8 px, the contrast is too low,
// an edge has too few ramp pixels or is placed to worse than 0.25 px, or the corner would move
// more than max(2 px, 4 % of a square) (OpenCV's start, after cornerSubPix, is nearer than that).
std::optional<Eigen::Vector2d> RefineSaddle(const cv::Mat& gray, double full_scale,
                                            const SaddleGrid& grid, int r, int c,
                                            double white_depth);

// Every corner refined, twice (the second time with the map of the refined corners); a corner
// that fails keeps its place and is reported unrefined in `refined`.
void RefineSaddles(const cv::Mat& gray, double full_scale, double white_depth, SaddleGrid* grid,
                   std::vector<bool>* refined);

// Each corner against where the grid's row and column through it put it (a cubic through the
// four nearest corners on each, a quadratic from one side at the board's edge): off beyond
// max(0.35 px, 2 % of a square, 3 × the line's own median misfit), through the prediction's
// noise gain, on both lines, or on the interpolating one by twice that. The worst first; one
// off is refined again from the prediction and dropped (set to nullopt) when it still
// disagrees. Returns how many were dropped.
int CheckSaddles(const cv::Mat& gray, double full_scale, double white_depth, SaddleGrid* grid,
                 std::vector<bool>* refined);

// The detection of a chessboard or ChArUco board from where its corners were first found
// (`grid`, row by row as board.corners() lists them; nullopt where not found): with `refine`,
// every corner refined and checked as above, and those that could not be refined dropped (their
// first place is often a pixel or more off: squares cut by the frame's edge or the image
// circle's, or too faint); without, kept as given. (chessboard_detector.cc)
ImageDetection SaddleDetection(const cv::Mat& image, double white_depth, bool refine,
                               const target::BoardGeometry& board, SaddleGrid grid);

}  // namespace orthocal::detect::internal
