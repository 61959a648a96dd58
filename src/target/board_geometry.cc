#include "orthocal/target/board_geometry.h"

#include <algorithm>
#include <cmath>

#include "orthocal/core/error.h"

namespace orthocal::target {

BoardGeometry::BoardGeometry(const TargetSpec& spec) : spec_(spec) {
  Validate(spec_, "target");
  if (spec_.is_chessboard()) {
    LayOutChessboard();
    return;
  }
  if (spec_.is_charuco()) {
    LayOutCharuco();
    return;
  }
  family_ = GetTagFamily(spec_.family);
  const double s = spec_.tag_size, p = spec_.pitch(), g = spec_.gap();
  for (int i = 0; i < spec_.tag_count(); ++i) {
    cells_.push_back(GetTagCells(spec_.family, spec_.first_id + i, spec_.border_bits));
  }
  for (int row = 0; row < spec_.rows; ++row) {
    for (int col = 0; col < spec_.cols; ++col) {
      const int id = spec_.first_id + row * spec_.cols + col;
      const double x0 = col * p, y0 = row * p;
      const double dx[4] = {0, s, s, 0}, dy[4] = {0, 0, s, s};
      for (int k = 0; k < 4; ++k) corners_.push_back({id, k, x0 + dx[k], y0 + dy[k]});
    }
  }
  for (int col = 0; col < spec_.cols; ++col) {
    x_values_.push_back(col * p);
    x_values_.push_back(col * p + s);
  }
  for (int row = 0; row < spec_.rows; ++row) {
    y_values_.push_back(row * p);
    y_values_.push_back(row * p + s);
  }
  // Three points along the middle of every gap segment between two neighbouring tags.
  for (int row = 0; row < spec_.rows; ++row) {
    for (int col = 0; col < spec_.cols; ++col) {
      const double x0 = col * p, y0 = row * p;
      for (double f : {0.25, 0.5, 0.75}) {
        if (col + 1 < spec_.cols) white_points_.emplace_back(x0 + s + 0.5 * g, y0 + f * s);
        if (row + 1 < spec_.rows) white_points_.emplace_back(x0 + f * s, y0 + s + 0.5 * g);
      }
    }
  }
  const TagCells& c = cells_.front();
  const double cell = s / c.border_cells;
  const double outside = c.offset * cell;  // cells a reversed-border family draws outside
  min_x_ = -outside;
  min_y_ = -outside;
  max_x_ = spec_.cols * p - g + outside;
  max_y_ = spec_.rows * p - g + outside;
  if (spec_.corner_squares) {
    min_x_ = std::min(min_x_, -g);
    min_y_ = std::min(min_y_, -g);
    max_x_ = std::max(max_x_, spec_.cols * p);
    max_y_ = std::max(max_y_, spec_.rows * p);
  }
  quiet_zone_ = std::max(g, 2.0 * cell);
}

// cols × rows inner corners at (col, row)·square; (cols + 1) × (rows + 1) squares around them,
// the one below and left of corner (0, 0) black.
void BoardGeometry::LayOutChessboard() {
  const double q = spec_.square;
  for (int row = 0; row < spec_.rows; ++row) {
    for (int col = 0; col < spec_.cols; ++col)
      corners_.push_back({row * spec_.cols + col, 0, col * q, row * q});
  }
  for (int col = 0; col < spec_.cols; ++col) x_values_.push_back(col * q);
  for (int row = 0; row < spec_.rows; ++row) y_values_.push_back(row * q);
  min_x_ = -q;
  min_y_ = -q;
  max_x_ = spec_.cols * q;
  max_y_ = spec_.rows * q;
  quiet_zone_ = q;
}

bool BoardGeometry::HasTag(int tag_id) const {
  return tag_id >= spec_.first_id && tag_id < spec_.first_id + spec_.tag_count();
}

int BoardGeometry::CornerIndex(int tag_id, int corner) const {
  if (spec_.is_checkered())
    return tag_id >= 0 && tag_id < spec_.tag_count() && corner == 0 ? tag_id : -1;
  if (!HasTag(tag_id) || corner < 0 || corner > 3) return -1;
  return 4 * (tag_id - spec_.first_id) + corner;
}

BoardCorner BoardGeometry::Corner(int tag_id, int corner) const {
  const int i = CornerIndex(tag_id, corner);
  if (i < 0) {
    throw InputError("tag " + std::to_string(tag_id) + " corner " + std::to_string(corner) +
                     " is not on this board");
  }
  return corners_[i];
}

double BoardGeometry::Reflectance(double x, double y) const {
  if (spec_.is_charuco()) return CharucoReflectance(x, y);
  if (spec_.is_chessboard()) {
    if (x < min_x_ || y < min_y_ || x >= max_x_ || y >= max_y_) return 1.0;
    const long i = static_cast<long>(std::floor(x / spec_.square)),
               j = static_cast<long>(std::floor(y / spec_.square));
    return (i + j) % 2 == 0 ? 0.0 : 1.0;
  }
  const double s = spec_.tag_size, p = spec_.pitch(), g = spec_.gap();
  if (spec_.corner_squares) {
    const double cx = std::floor((x + g) / p), cy = std::floor((y + g) / p);
    if (cx >= 0 && cx <= spec_.cols && cy >= 0 && cy <= spec_.rows && x >= cx * p - g &&
        x < cx * p && y >= cy * p - g && y < cy * p) {
      return 0.0;
    }
  }
  // The nearest tag; its drawing may reach outside its square (reversed-border families).
  const int col =
      std::clamp(static_cast<int>(std::floor((x - 0.5 * s) / p + 0.5)), 0, spec_.cols - 1);
  const int row =
      std::clamp(static_cast<int>(std::floor((y - 0.5 * s) / p + 0.5)), 0, spec_.rows - 1);
  const TagCells& c = cells_[row * spec_.cols + col];
  const double cell = s / c.border_cells;
  // Cell coordinates with row 0 at the top of the upright tag, i.e. at high board y.
  const double u = (x - col * p) / cell + c.offset;
  const double v = (row * p + s - y) / cell + c.offset;
  if (u < 0 || v < 0 || u >= c.cells || v >= c.cells) return 1.0;
  const int value = c.at(static_cast<int>(v), static_cast<int>(u));
  return value == 1 ? 0.0 : 1.0;
}

std::vector<BlackRectangle> BoardGeometry::BlackRectangles() const {
  if (spec_.is_charuco()) return CharucoRectangles();
  std::vector<BlackRectangle> out;
  if (spec_.is_chessboard()) {
    const double q = spec_.square;
    for (int j = -1; j < spec_.rows; ++j) {
      for (int i = -1; i < spec_.cols; ++i) {
        if ((i + j + 2) % 2 == 0) out.push_back({i * q, j * q, (i + 1) * q, (j + 1) * q});
      }
    }
    return out;
  }
  const double s = spec_.tag_size, p = spec_.pitch(), g = spec_.gap();
  for (int row = 0; row < spec_.rows; ++row) {
    for (int col = 0; col < spec_.cols; ++col) {
      const TagCells& c = cells_[row * spec_.cols + col];
      const double cell = s / c.border_cells;
      const double left = col * p - c.offset * cell, top = row * p + s + c.offset * cell;
      for (int r = 0; r < c.cells; ++r) {
        for (int k = 0; k < c.cells;) {
          if (c.at(r, k) != 1) {
            ++k;
            continue;
          }
          int end = k;
          while (end < c.cells && c.at(r, end) == 1) ++end;
          out.push_back({left + k * cell, top - (r + 1) * cell, left + end * cell, top - r * cell});
          k = end;
        }
      }
    }
  }
  if (spec_.corner_squares) {
    for (int cy = 0; cy <= spec_.rows; ++cy) {
      for (int cx = 0; cx <= spec_.cols; ++cx) {
        out.push_back({cx * p - g, cy * p - g, cx * p, cy * p});
      }
    }
  }
  return out;
}

}  // namespace orthocal::target
