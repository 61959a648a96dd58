// A held-out view's pose (compare's protocol): from the method's own normalised points where it
// has them, and where it has too few, from its projection inverted numerically. Truth: a pose
// chosen here, projected through a known lens.

#include "orthocal/compare/view_pose.h"

#include <cmath>

#include <gtest/gtest.h>

namespace orthocal::compare {
namespace {

// A pinhole with strong barrel distortion, 800 × 600.
std::optional<Eigen::Vector2d> Lens(const Eigen::Vector3d& p) {
  if (!(p.z() > 0)) return std::nullopt;
  const double x = p.x() / p.z(), y = p.y() / p.z(), r2 = x * x + y * y;
  const double d = 1 - 0.3 * r2 + 0.08 * r2 * r2;
  return Eigen::Vector2d(400 + 500 * d * x, 300 + 500 * d * y);
}

TEST(ViewPose, StartsFromTheInvertedProjectionWhereTheMethodPlacesTooFew) {
  const std::array<double, 6> truth = {0.3, -0.2, 0.1, 0.05, -0.02, 0.6};
  std::vector<Eigen::Vector3d> board;
  std::vector<Eigen::Vector2d> pixel;
  for (int i = 0; i < 6; ++i) {
    for (int j = 0; j < 4; ++j) {
      board.emplace_back(0.04 * i - 0.1, 0.04 * j - 0.06, 0.0);
      pixel.push_back(*Lens(ApplyPose(truth, board.back())));
    }
  }
  // The method places only two of the 24 corners; the rest it cannot.
  std::vector<std::optional<Eigen::Vector2d>> normalised(board.size());
  for (int k : {0, 5}) {
    const Eigen::Vector3d c = ApplyPose(truth, board[k]);
    normalised[k] = Eigen::Vector2d(c.x() / c.z(), c.y() / c.z());
  }
  const std::array<double, 6> pose = FitViewPose(Lens, board, normalised, pixel);
  for (size_t k = 0; k < 6; ++k) EXPECT_NEAR(pose[k], truth[k], 1e-6) << k;
  // None placed at all: the numerical inverse alone.
  const std::array<double, 6> again =
      FitViewPose(Lens, board, std::vector<std::optional<Eigen::Vector2d>>(board.size()), pixel);
  for (size_t k = 0; k < 6; ++k) EXPECT_NEAR(again[k], truth[k], 1e-6) << k;
}

}  // namespace
}  // namespace orthocal::compare
