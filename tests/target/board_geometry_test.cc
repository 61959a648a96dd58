#include "orthocal/target/board_geometry.h"

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

#include <gtest/gtest.h>

#include "test_support.h"

namespace orthocal::target {
namespace {

TargetSpec Kalibr() { return TargetSpec{}; }  // the defaults are Kalibr's 6 x 6 grid

TEST(BoardGeometry, CornersFormAFullCartesianLattice) {
  TargetSpec spec = Kalibr();
  spec.rows = 4;
  spec.cols = 5;
  const BoardGeometry b(spec);
  ASSERT_EQ(b.corners().size(), 80u);
  ASSERT_EQ(b.x_values().size(), 10u);
  ASSERT_EQ(b.y_values().size(), 8u);
  std::set<std::pair<double, double>> seen;
  for (const BoardCorner& c : b.corners()) seen.insert({c.x, c.y});
  EXPECT_EQ(seen.size(), 80u);  // no two corners coincide
  for (double x : b.x_values()) {
    for (double y : b.y_values()) EXPECT_TRUE(seen.count({x, y})) << x << ", " << y;
  }
}

// A chessboard: its inner corners are the "tags" (one corner each, id row·cols + col), and every
// corner is where four squares meet, two black on one diagonal: checked by point samples a
// tenth of a square away on each side, independent of how the squares are laid out.
TEST(BoardGeometry, AChessboardsCornersAreWhereFourSquaresMeet) {
  TargetSpec spec;
  spec.type = "chessboard";
  spec.cols = 9;
  spec.rows = 6;
  spec.square = 0.02;
  const BoardGeometry b(spec);
  ASSERT_EQ(b.corners().size(), 54u);
  EXPECT_EQ(b.x_values().size(), 9u);
  EXPECT_EQ(b.y_values().size(), 6u);
  const double d = 0.1 * spec.square;
  for (const BoardCorner& c : b.corners()) {
    EXPECT_EQ(c.corner, 0);
    EXPECT_EQ(b.CornerIndex(c.tag_id, 0), c.tag_id);
    EXPECT_DOUBLE_EQ(c.x, (c.tag_id % 9) * spec.square);
    EXPECT_DOUBLE_EQ(c.y, (c.tag_id / 9) * spec.square);
    const double ne = b.Reflectance(c.x + d, c.y + d), sw = b.Reflectance(c.x - d, c.y - d);
    const double nw = b.Reflectance(c.x - d, c.y + d), se = b.Reflectance(c.x + d, c.y - d);
    EXPECT_EQ(ne, sw) << c.tag_id;
    EXPECT_EQ(nw, se) << c.tag_id;
    EXPECT_NE(ne, nw) << c.tag_id;
  }
  EXPECT_EQ(b.CornerIndex(0, 1), -1);
  EXPECT_EQ(b.CornerIndex(54, 0), -1);
  // (cols + 1) × (rows + 1) squares, half of them black (rounded up), and white beyond them.
  const std::vector<BlackRectangle> black = b.BlackRectangles();
  EXPECT_EQ(black.size(), 35u);
  for (const BlackRectangle& r : black)
    EXPECT_EQ(b.Reflectance(0.5 * (r.x0 + r.x1), 0.5 * (r.y0 + r.y1)), 0.0);
  EXPECT_EQ(b.Reflectance(-1.5 * spec.square, 0.5 * spec.square), 1.0);
  EXPECT_EQ(b.Reflectance(9.5 * spec.square, 0.5 * spec.square), 1.0);
}

TEST(BoardGeometry, FollowsKalibrsConvention) {
  const BoardGeometry b(Kalibr());
  const double s = 0.088, p = 0.088 * 1.3;
  // Tag id = row·cols + col; corner 0 at (col, row)·(1 + spacing)·size; then (s,0), (s,s), (0,s).
  const BoardCorner c = b.Corner(14, 2);  // row 2, col 2
  EXPECT_DOUBLE_EQ(c.x, 2 * p + s);
  EXPECT_DOUBLE_EQ(c.y, 2 * p + s);
  EXPECT_DOUBLE_EQ(b.Corner(7, 1).x, p + s);
  EXPECT_DOUBLE_EQ(b.Corner(7, 1).y, p);
  EXPECT_DOUBLE_EQ(b.Corner(7, 3).x, p);
  EXPECT_DOUBLE_EQ(b.Corner(7, 3).y, p + s);
  for (size_t i = 0; i < b.corners().size(); ++i) {
    EXPECT_EQ(b.CornerIndex(b.corners()[i].tag_id, b.corners()[i].corner), static_cast<int>(i));
  }
  EXPECT_EQ(b.CornerIndex(36, 0), -1);
  EXPECT_EQ(b.CornerIndex(3, 4), -1);
  EXPECT_THROW(b.Corner(99, 0), InputError);
}

TEST(BoardGeometry, AgreesWithYacsCornerFiles) {
  const char* root = std::getenv("ORTHOCAL_REALDATA");
  if (root == nullptr) GTEST_SKIP() << "ORTHOCAL_REALDATA is not set; skipping the yac board check";
  const std::filesystem::path dir = std::filesystem::path(root) / "yac/mocap/corners/data";
  if (!std::filesystem::exists(dir)) GTEST_SKIP() << dir << " is missing";
  const BoardGeometry b(Kalibr());
  int checked = 0;
  for (const auto& entry : std::filesystem::directory_iterator(dir)) {
    std::ifstream in(entry.path());
    std::string line;
    while (std::getline(in, line)) {
      if (line.empty() || line[0] == '#') continue;
      std::stringstream ss(line);
      std::vector<std::string> f;
      std::string cell;
      while (std::getline(ss, cell, ',')) f.push_back(cell);
      ASSERT_EQ(f.size(), 12u) << line;
      const BoardCorner c = b.Corner(std::stoi(f[10]), std::stoi(f[11]));
      EXPECT_NEAR(c.x, std::stod(f[7]), 1e-6) << line;
      EXPECT_NEAR(c.y, std::stod(f[8]), 1e-6) << line;
      ++checked;
    }
  }
  EXPECT_GT(checked, 100);
}

TEST(BoardGeometry, ReflectanceFollowsTheTagCells) {
  for (int border_bits : {1, 2}) {
    TargetSpec spec = Kalibr();
    spec.border_bits = border_bits;
    spec.corner_squares = border_bits == 2;
    const BoardGeometry b(spec);
    const double cell = b.cell_size(), p = spec.pitch();
    for (int id : {0, 9, 35}) {
      const TagCells cells = GetTagCells(spec.family, id, border_bits);
      const int row = id / spec.cols, col = id % spec.cols;
      for (int r = 0; r < cells.cells; ++r) {
        for (int c = 0; c < cells.cells; ++c) {
          // Cell row 0 is the top of the upright tag, at the high-y edge of its square.
          const double x = col * p + (c + 0.5) * cell;
          const double y = row * p + spec.tag_size - (r + 0.5) * cell;
          EXPECT_EQ(b.Reflectance(x, y), cells.at(r, c) == 1 ? 0.0 : 1.0)
              << id << " " << r << " " << c;
        }
      }
    }
    for (const Eigen::Vector2d& w : b.white_points()) EXPECT_EQ(b.Reflectance(w.x(), w.y()), 1.0);
    EXPECT_EQ(b.white_points().size(), 2u * 3u * 6u * 5u);
    // Corner squares sit in the gap crossings, including the outer ones.
    const double g = spec.gap();
    EXPECT_EQ(b.Reflectance(-0.5 * g, -0.5 * g), border_bits == 2 ? 0.0 : 1.0);
    EXPECT_EQ(b.Reflectance(p - 0.5 * g, 3 * p - 0.5 * g), border_bits == 2 ? 0.0 : 1.0);
    EXPECT_EQ(b.Reflectance(p - 0.5 * g, 3 * p + 0.5 * spec.tag_size),
              1.0);  // a gap, not a crossing
    EXPECT_DOUBLE_EQ(b.quiet_zone(), std::max(g, 2 * cell));
  }
}

}  // namespace
}  // namespace orthocal::target
