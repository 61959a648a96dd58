#include "orthocal/sim/camera_model.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "test_support.h"

namespace orthocal::sim {
namespace {

CameraModel Brown() {
  CameraModel c;
  c.width = 752;
  c.height = 480;
  c.fx = 458.654;
  c.fy = 457.296;
  c.cx = 367.215;
  c.cy = 248.375;
  c.distortion = CameraModel::Distortion::kBrownConrady;
  c.k1 = -0.28340811;  // the EuRoC cam0 lens
  c.k2 = 0.07395907;
  c.p1 = 0.00019359;
  c.p2 = 1.76187114e-05;
  return c;
}

CameraModel Fisheye() {
  CameraModel c;
  c.width = 1024;
  c.height = 1024;
  c.fx = c.fy = 380.8;
  c.cx = 510.4;
  c.cy = 514.3;
  c.distortion = CameraModel::Distortion::kKannalaBrandt;
  c.k1 = 0.0104;  // a TUM-VI-like equidistant lens
  c.k2 = -0.0042;
  c.k3 = 0.0011;
  c.k4 = -0.0002;
  return c;
}

void ExpectRoundTrip(const CameraModel& c) {
  int tested = 0;
  for (int v = 0; v < c.height; v += 37) {
    for (int u = 0; u < c.width; u += 41) {
      const Eigen::Vector2d pixel(u + 0.25, v - 0.125);
      const auto ray = c.Unproject(pixel);
      if (!ray) continue;
      const auto back = c.Project(*ray * 2.5);
      ASSERT_TRUE(back.has_value());
      EXPECT_LT((*back - pixel).norm(), 1e-9) << u << ", " << v;
      ++tested;
    }
  }
  EXPECT_GT(tested, 100);
}

TEST(CameraModel, BrownConradyRoundTrips) { ExpectRoundTrip(Brown()); }
TEST(CameraModel, KannalaBrandtRoundTrips) { ExpectRoundTrip(Fisheye()); }

TEST(CameraModel, PinholeFollowsOpenCvsConvention) {
  CameraModel c;
  const auto p = c.Project(Eigen::Vector3d(0, 0, 1));
  EXPECT_EQ(p->x(), c.cx);
  EXPECT_EQ(p->y(), c.cy);
  EXPECT_FALSE(c.Project(Eigen::Vector3d(0, 0, -1)).has_value());
}

TEST(CameraModel, RefusesPastTheFold) {
  // Strong barrel distortion folds back beyond r ≈ 1.3: such pixels have no ray.
  CameraModel c = Brown();
  c.k1 = -0.5;
  c.k2 = 0.0;
  EXPECT_FALSE(c.Unproject(Eigen::Vector2d(c.cx + 2.0 * c.fx, c.cy)).has_value());
}

TEST(CameraModel, ValidateNamesTheProblem) {
  CameraModel c;
  c.fx = 0;
  EXPECT_THAT(orthocal::testing::ErrorOf([&] { c.Validate("scene.json: camera"); }),
              ::testing::HasSubstr("scene.json: camera: camera fx and fy must be positive"));
  c = CameraModel();
  c.width = 2;
  EXPECT_THAT(orthocal::testing::ErrorOf([&] { c.Validate("s"); }),
              ::testing::HasSubstr("width and height"));
}

}  // namespace
}  // namespace orthocal::sim
