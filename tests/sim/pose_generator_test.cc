// The simulator's many views: the pose generator's promises, checked against the camera truth.
#include <cmath>

#include <gtest/gtest.h>

#include "orthocal/core/error.h"
#include "orthocal/sim/ground_truth.h"
#include "orthocal/sim/scene.h"
#include "orthocal/target/board_geometry.h"

namespace orthocal::sim {
namespace {

Scene Generated(double in_view, int seed) {
  return ParseScene(R"({"type": "camera",
    "target": {"type": "aprilgrid", "family": "tag36h11", "rows": 5, "cols": 6, "tag_size": 0.03, "tag_spacing": 0.3},
    "camera": {"width": 640, "height": 480, "fx": 420, "fy": 421, "cx": 321.5, "cy": 238.5,
               "model": "brown_conrady", "k1": -0.2, "k2": 0.04},
    "pose_generator": {"count": 25, "distance": [0.25, 0.45], "max_tilt_deg": 40, "max_roll_deg": 10,
                       "margin_px": 6, "in_view": )" +
                        std::to_string(in_view) + R"(, "seed": )" + std::to_string(seed) + R"(},
    "levels": [1.0]})",
                    "generated", ".");
}

TEST(PoseGenerator, KeepsItsPromisesAboutRangeTiltAndView) {
  for (double in_view : {1.0, 0.6}) {
    const Scene scene = Generated(in_view, 3);
    ASSERT_EQ(scene.views.size(), 25u);
    const target::BoardGeometry board(scene.target);
    double left = 1e9, right = -1e9, top = 1e9, bottom = -1e9;
    for (int v = 0; v < 25; ++v) {
      const CameraTruth truth(SceneForView(scene, v));
      // The board's centre: at a range within [min, max].
      const Eigen::Vector3d centre =
          truth.rotation() *
              Eigen::Vector3d(0.5 * (board.x_values().front() + board.x_values().back()),
                              0.5 * (board.y_values().front() + board.y_values().back()), 0) +
          truth.translation();
      EXPECT_GE(centre.norm(), 0.25 - 1e-9) << v;
      EXPECT_LE(centre.norm(), 0.45 + 1e-9) << v;
      // Seen no more than 70° from its normal.
      const Eigen::Vector3d normal = truth.rotation().col(2);
      EXPECT_LT(std::acos(std::abs(normal.dot(centre.normalized()))), 70.0 * M_PI / 180) << v;
      // The fraction of tag corners `margin_px` inside the frame.
      int inside = 0, all = 0;
      for (int id = scene.target.first_id; id < scene.target.first_id + scene.target.tag_count();
           ++id) {
        for (int k = 0; k < 4; ++k) {
          const target::BoardCorner b = board.Corner(id, k);
          const auto p = truth.PixelOfBoard({b.x, b.y}, 1.0);
          ++all;
          if (p && p->x() >= 6 - 1e-6 && p->y() >= 6 - 1e-6 && p->x() <= 640 - 7 + 1e-6 &&
              p->y() <= 480 - 7 + 1e-6) {
            ++inside;
            left = std::min(left, p->x()), right = std::max(right, p->x());
            top = std::min(top, p->y()), bottom = std::max(bottom, p->y());
          }
        }
      }
      EXPECT_GE(inside, static_cast<int>(std::floor(in_view * all))) << v;
    }
    // Together the views reach every edge of the frame.
    EXPECT_LT(left, 0.1 * 640);
    EXPECT_GT(right, 0.9 * 640);
    EXPECT_LT(top, 0.1 * 480);
    EXPECT_GT(bottom, 0.9 * 480);
  }
}

TEST(PoseGenerator, TheSeedDecides) {
  const Scene a = Generated(1.0, 3), b = Generated(1.0, 3), c = Generated(1.0, 4);
  ASSERT_EQ(a.views.size(), b.views.size());
  for (size_t v = 0; v < a.views.size(); ++v) {
    EXPECT_EQ(a.views[v].distance, b.views[v].distance);
    EXPECT_EQ(a.views[v].rotation_deg, b.views[v].rotation_deg);
  }
  EXPECT_NE(a.views[0].rotation_deg, c.views[0].rotation_deg);
}

TEST(PoseGenerator, RefusesWhatCannotBeGenerated) {
  EXPECT_THROW(
      ParseScene(
          R"({"type": "camera", "target": {"rows": 2, "cols": 2, "tag_size": 0.05, "tag_spacing": 0.3},
      "pose_generator": {"count": 4, "distance": [0.3, 0.2]}})",
          "s", "."),
      InputError);
  EXPECT_THROW(
      ParseScene(
          R"({"type": "camera", "target": {"rows": 2, "cols": 2, "tag_size": 0.05, "tag_spacing": 0.3},
      "pose_generator": {"count": 4, "distance": [0.2, 0.3], "in_view": 0}})",
          "s", "."),
      InputError);
  // A board that cannot fit in the frame at that range.
  EXPECT_THROW(
      ParseScene(
          R"({"type": "camera", "target": {"rows": 8, "cols": 8, "tag_size": 0.2, "tag_spacing": 0.3},
      "pose_generator": {"count": 4, "distance": [0.2, 0.3]}})",
          "s", "."),
      InputError);
}

}  // namespace
}  // namespace orthocal::sim
