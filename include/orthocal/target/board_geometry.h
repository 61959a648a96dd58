#pragma once
// The geometry of an aprilgrid target (or a chessboard: its inner corners, as "tags" with one
// corner each, id row·cols + col, and its squares) in its board frame (docs/targets.md, Kalibr
// convention):
//
//  * tag id = first_id + row·cols + col;
//  * tag (row, col) has corner 0 at (col, row)·(1 + spacing)·size;
//  * corners 0..3 are (0,0), (s,0), (s,s), (0,s) relative to corner 0, counter-clockwise with
//    board y up. Drawn upright (board y up on the page), libapriltag reports corner k of a tag at
//    board corner k.
//
// With every tag visible, the corners form a full Cartesian lattice: 2·cols x values times
// 2·rows y values. Corner squares (Kalibr) are black squares of the gap's size at all
// (rows + 1)·(cols + 1) crossings of the gaps, touching the tags' corners diagonally.
//
// A ChArUco board of squares_x × squares_y squares spans [0, squares_x] × [0, squares_y]
// squares, board y up: OpenCV's charuco corner i, in its board frame (y down, from the top left)
// at ((i mod cols) + 1, (i div cols) + 1) squares, is here at ((i mod cols) + 1,
// squares_y − 1 − (i div cols)) squares.

#include <vector>

#include <Eigen/Core>

#include "orthocal/target/tag_family.h"
#include "orthocal/target/target_spec.h"

namespace orthocal::target {

struct BoardCorner {
  int tag_id = 0;
  int corner = 0;  // 0..3, libapriltag's order
  double x = 0.0, y = 0.0;
};

// A ChArUco board's marker: its dictionary id and its black square's corners in OpenCV's order
// (top left, top right, bottom right, bottom left of the upright marker, clockwise on the page).
struct BoardMarker {
  int id = 0;
  Eigen::Vector2d corners[4];
};

// An axis-aligned black rectangle in board units, [x0, x1] × [y0, y1].
struct BlackRectangle {
  double x0, y0, x1, y1;
};

class BoardGeometry {
 public:
  // Validates the spec (throws InputError) and lays out the board.
  explicit BoardGeometry(const TargetSpec& spec);

  const TargetSpec& spec() const { return spec_; }
  const TagFamilyInfo& family() const { return family_; }
  // A tag's cell (a chessboard's square).
  // A ChArUco board's cell is a marker's.
  double cell_size() const {
    if (spec_.is_chessboard()) return spec_.square;
    if (spec_.is_charuco()) return spec_.marker / marker_cells_;
    return spec_.tag_size / cells_.front().border_cells;
  }
  // A ChArUco board's markers, in id order (empty for other targets).
  const std::vector<BoardMarker>& markers() const { return markers_; }
  // The marker in square (i, j) of a ChArUco board, counted in OpenCV's frame (column i from the
  // left, row j from the top), or -1 for a black square or one off the board.
  int MarkerAt(int i, int j) const {
    const int sx = spec_.cols + 1;
    if (!spec_.is_charuco() || i < 0 || j < 0 || i >= sx || j > spec_.rows) return -1;
    return marker_of_square_[static_cast<size_t>(j) * sx + i];
  }

  // All corners, tag by tag in id order, corners 0..3 within a tag.
  const std::vector<BoardCorner>& corners() const { return corners_; }
  // The lattice's distinct x and y values, ascending.
  const std::vector<double>& x_values() const { return x_values_; }
  const std::vector<double>& y_values() const { return y_values_; }
  // Index into corners() of (tag id, corner), or -1 when the id is not on this board.
  int CornerIndex(int tag_id, int corner) const;
  BoardCorner Corner(int tag_id, int corner) const;
  bool HasTag(int tag_id) const;

  // Points in the white gaps between tags (three per gap segment, away from corner squares),
  // where brightness can be sampled when there are no flats.
  const std::vector<Eigen::Vector2d>& white_points() const { return white_points_; }

  // The extent of everything black, and the quiet zone: the white margin around it that detection
  // needs, the larger of the gap and two cells.
  double min_x() const { return min_x_; }
  double min_y() const { return min_y_; }
  double max_x() const { return max_x_; }
  double max_y() const { return max_y_; }
  double quiet_zone() const { return quiet_zone_; }

  // Reflectance at a board point: 0 on black, 1 on white (a point sample; rendering integrates it
  // over each pixel). Defined everywhere; outside the board it is white.
  double Reflectance(double x, double y) const;
  // The black parts as rectangles (runs of black cells merged along rows), for vector output.
  std::vector<BlackRectangle> BlackRectangles() const;

 private:
  void LayOutChessboard();
  void LayOutCharuco();
  double CharucoReflectance(double x, double y) const;
  std::vector<BlackRectangle> CharucoRectangles() const;
  TargetSpec spec_;
  TagFamilyInfo family_;
  std::vector<TagCells> cells_;  // per tag, in id order
  std::vector<BoardCorner> corners_;
  std::vector<double> x_values_, y_values_;
  std::vector<Eigen::Vector2d> white_points_;
  // ChArUco: per square (row-major from the top left) its marker or -1; per marker its cells.
  std::vector<int> marker_of_square_;
  std::vector<std::vector<int>> marker_bits_;
  std::vector<BoardMarker> markers_;
  int marker_cells_ = 1;
  double min_x_ = 0, min_y_ = 0, max_x_ = 0, max_y_ = 0, quiet_zone_ = 0;
};

}  // namespace orthocal::target
