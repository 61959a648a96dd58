// A ChArUco board's layout (board_geometry.h): OpenCV 4.6's cv::aruco::CharucoBoard, drawn with
// board y up.

#include <algorithm>
#include <cmath>

#include "orthocal/target/aruco_dictionary.h"
#include "orthocal/target/board_geometry.h"

namespace orthocal::target {

void BoardGeometry::LayOutCharuco() {
  const double q = spec_.square;
  const int sx = spec_.cols + 1, sy = spec_.rows + 1;
  const double height = sy * q;
  for (int r = 0; r < spec_.rows; ++r) {
    for (int c = 0; c < spec_.cols; ++c)
      corners_.push_back({r * spec_.cols + c, 0, (c + 1) * q, (sy - 1 - r) * q});
  }
  for (int c = 0; c < spec_.cols; ++c) x_values_.push_back((c + 1) * q);
  for (int k = 1; k <= spec_.rows; ++k) y_values_.push_back(k * q);
  // The squares row by row from the top left, which is black; a marker in every white one.
  const ArucoDictionaryInfo dictionary = GetArucoDictionary(spec_.dictionary);
  marker_cells_ = dictionary.bits + 2;
  const double inset = 0.5 * (q - spec_.marker), m = spec_.marker;
  marker_of_square_.assign(static_cast<size_t>(sx) * sy, -1);
  for (int j = 0; j < sy; ++j) {
    for (int i = 0; i < sx; ++i) {
      if ((i + j) % 2 == 0) continue;
      const int id = static_cast<int>(markers_.size());
      marker_of_square_[static_cast<size_t>(j) * sx + i] = id;
      const double left = i * q + inset, top = height - (j * q + inset);
      BoardMarker marker;
      marker.id = id;
      marker.corners[0] = {left, top};
      marker.corners[1] = {left + m, top};
      marker.corners[2] = {left + m, top - m};
      marker.corners[3] = {left, top - m};
      markers_.push_back(marker);
    }
  }
  marker_bits_ = ArucoMarkerCells(spec_.dictionary, static_cast<int>(markers_.size()));
  min_x_ = 0;
  min_y_ = 0;
  max_x_ = sx * q;
  max_y_ = height;
  quiet_zone_ = q;
}

double BoardGeometry::CharucoReflectance(double x, double y) const {
  const double q = spec_.square;
  const int sx = spec_.cols + 1, sy = spec_.rows + 1;
  const double down = max_y_ - y;  // OpenCV's board y
  if (!(x >= 0 && x < max_x_ && down >= 0 && down < max_y_)) return 1.0;
  const int i = std::min(sx - 1, static_cast<int>(std::floor(x / q))),
            j = std::min(sy - 1, static_cast<int>(std::floor(down / q)));
  const int marker = marker_of_square_[static_cast<size_t>(j) * sx + i];
  if (marker < 0) return 0.0;
  const double inset = 0.5 * (q - spec_.marker), cell = spec_.marker / marker_cells_;
  const double u = (x - i * q - inset) / cell, v = (down - j * q - inset) / cell;
  if (u < 0 || v < 0 || u >= marker_cells_ || v >= marker_cells_) return 1.0;
  const std::vector<int>& bits = marker_bits_[marker];
  return bits[static_cast<size_t>(v) * marker_cells_ + static_cast<size_t>(u)] == 1 ? 0.0 : 1.0;
}

std::vector<BlackRectangle> BoardGeometry::CharucoRectangles() const {
  std::vector<BlackRectangle> out;
  const double q = spec_.square, cell = spec_.marker / marker_cells_;
  const int sx = spec_.cols + 1, sy = spec_.rows + 1;
  for (int j = 0; j < sy; ++j) {
    for (int i = 0; i < sx; ++i) {
      const double top = max_y_ - j * q;
      if ((i + j) % 2 == 0) {
        out.push_back({i * q, top - q, (i + 1) * q, top});
        continue;
      }
      // The marker's black cells, runs along each row merged.
      const BoardMarker& marker = markers_[marker_of_square_[static_cast<size_t>(j) * sx + i]];
      const std::vector<int>& bits = marker_bits_[marker.id];
      const double left = marker.corners[0].x(), mtop = marker.corners[0].y();
      for (int r = 0; r < marker_cells_; ++r) {
        for (int k = 0; k < marker_cells_;) {
          if (bits[r * marker_cells_ + k] != 1) {
            ++k;
            continue;
          }
          int end = k;
          while (end < marker_cells_ && bits[r * marker_cells_ + end] == 1) ++end;
          out.push_back(
              {left + k * cell, mtop - (r + 1) * cell, left + end * cell, mtop - r * cell});
          k = end;
        }
      }
    }
  }
  return out;
}

}  // namespace orthocal::target
