#pragma once
// The target spec (docs/formats.md, "Target spec", contract): what grid of AprilTags is on the
// board.
//
//   { "type": "aprilgrid", "family": "tag36h11", "rows": 6, "cols": 6,
//     "tag_size": 0.088, "tag_spacing": 0.3, "border_bits": 2, "corner_squares": true,
//     "first_id": 0, "units": "m" }
//
// tag_size is the outer black edge of one tag; tag_spacing is the gap between tags divided by
// tag_size (Kalibr's convention). border_bits 2 with corner squares is Kalibr's aprilgrid;
// border_bits 1 without squares is a grid of AprilRobotics tag images. Kalibr's own target yaml
// (target_type: 'aprilgrid', tagRows/tagCols or tag_rows/tag_cols, tagSize, tagSpacing) is read
// as well, and means border_bits 2 with corner squares.
//
// The second type is a chessboard, the classical solvers' target (orthocal compare):
//
//   { "type": "chessboard", "cols": 9, "rows": 6, "square": 0.025, "units": "m" }
//
// with cols × rows inner corners; corner (row, col) is at (col, row)·square in the board frame,
// in OpenCV's order (row by row). The tag fields are unused for it. "detector" (optional) is
// "orthocal" (the default: OpenCV finds the grid, orthocal refines and checks every corner),
// "sb" (findChessboardCornersSB alone) or "classic" (findChessboardCorners with cornerSubPix
// over 11 × 11 pixels, as OpenCV's sample calibration program does).
//
// The third is a ChArUco board, laid out as OpenCV 4.6's cv::aruco::CharucoBoard:
//
//   { "type": "charuco", "squares_x": 5, "squares_y": 7, "square": 0.04, "marker": 0.02,
//     "dictionary": "DICT_4X4_50", "units": "m" }
//
// squares_x × squares_y squares, the top-left one black, marker k of the dictionary in the k-th
// white square row by row from the top; its (squares_x − 1) × (squares_y − 1) inner corners are
// numbered as OpenCV numbers them (row by row from the top left). They are stored as cols × rows
// inner corners, as a chessboard's. "detector" is "orthocal" (the default: OpenCV finds the
// markers, orthocal places and refines every corner) or "opencv" (interpolateCornersCharuco
// from the markers, as OpenCV's samples do).

#include <string>

namespace orthocal::target {

// The most rows or columns of tags (or a chessboard's inner corners) a spec may have: 500.
// Listed in docs/formats.md.
constexpr int kMaxTargetSide = 500;

struct TargetSpec {
  std::string type = "aprilgrid";
  std::string family = "tag36h11";
  int rows = 6;
  int cols = 6;
  double tag_size = 0.088;
  double tag_spacing = 0.3;
  int border_bits = 2;
  bool corner_squares = true;
  int first_id = 0;
  std::string units = "m";
  double square = 0.0;                // chessboard only: the side of one square
  std::string detector = "orthocal";  // chessboard: "orthocal", "sb" or "classic"; ChArUco:
                                      // "orthocal" or "opencv"
  double marker = 0.0;                // ChArUco only: the side of a marker's black square
  std::string dictionary;             // ChArUco only: OpenCV's name, "DICT_4X4_50"

  bool is_chessboard() const { return type == "chessboard"; }
  bool is_charuco() const { return type == "charuco"; }
  // A chessboard or a ChArUco board: its corners are the squares' inner crossings, one per
  // "tag" (id = corner number, corner 0), and no white gaps run between them.
  bool is_checkered() const { return is_chessboard() || is_charuco(); }
  // "points": a target known only by the board points of its corners, as a corner file from
  // another detector gives them (no spec file names this type).
  bool is_points() const { return type == "points"; }

  double gap() const { return tag_spacing * tag_size; }
  double pitch() const { return tag_size * (1.0 + tag_spacing); }
  // Tags, or for a chessboard its inner corners.
  int tag_count() const { return rows * cols; }
};

// Parses a spec from JSON or Kalibr yaml text; `source` names it in messages (a path, or
// "manifest.json: target"). Throws InputError for malformed text, a wrong type, an unknown
// family or field, and everything Validate rejects.
TargetSpec ParseTargetSpec(const std::string& text, const std::string& source);
// Reads and parses a file (.json, or .yaml/.yml for Kalibr).
TargetSpec LoadTargetSpec(const std::string& path);
// Throws InputError naming `source` and the field for: an unknown family, rows or cols < 1
// or > kMaxTargetSide,
// tag_size or tag_spacing <= 0 or not finite, border_bits other than 1 or 2 (2 only for
// the classic square families), corner squares on a family whose bits reach outside its border,
// first_id < 0, or ids beyond the family's size.
void Validate(const TargetSpec& spec, const std::string& source);
// The spec as JSON text (the contract format), for manifests and truth files.
std::string ToJson(const TargetSpec& spec);

}  // namespace orthocal::target
