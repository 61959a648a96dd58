#include "orthocal/model/camera_model.h"

#include <cmath>
#include <random>

#include <gtest/gtest.h>

namespace orthocal::model {
namespace {

constexpr CoreProjection kCores[] = {CoreProjection::kPinhole, CoreProjection::kEquidistant,
                                     CoreProjection::kStereographic};

// A camera-frame direction at `angle` from the axis (radians) and azimuth `phi`.
Eigen::Vector3d Direction(double angle, double phi) {
  return Eigen::Vector3d(std::sin(angle) * std::cos(phi), std::sin(angle) * std::sin(phi),
                         std::cos(angle));
}

TEST(CoreProjection, EachCoreMapsTheAngleFromTheAxisAsItsFormulaSays) {
  for (double angle : {0.1, 0.7, 1.3}) {
    const Eigen::Vector3d p = 2.5 * Direction(angle, 0.4);
    EXPECT_NEAR(CoreFromPoint(CoreProjection::kPinhole, p).norm(), std::tan(angle), 1e-12);
    EXPECT_NEAR(CoreFromPoint(CoreProjection::kEquidistant, p).norm(), angle, 1e-12);
    EXPECT_NEAR(CoreFromPoint(CoreProjection::kStereographic, p).norm(), 2 * std::tan(angle / 2),
                1e-12);
    // Every core keeps the azimuth.
    for (CoreProjection core : kCores) {
      const Eigen::Vector2d u = CoreFromPoint(core, p);
      EXPECT_NEAR(std::atan2(u.y(), u.x()), 0.4, 1e-12) << CoreName(core);
    }
  }
}

TEST(CoreProjection, TheRayOfUIsThePointsDirectionWithinEachCoresRange) {
  for (CoreProjection core : kCores) {
    // Pinhole up to 85°, the others past 90° (to 170°).
    const double widest = core == CoreProjection::kPinhole ? 85.0 : 170.0;
    for (double deg = 0; deg <= widest; deg += 5) {
      for (double phi : {0.0, 1.1, 2.9, -2.2}) {
        const Eigen::Vector3d d = Direction(deg * M_PI / 180, phi);
        const Eigen::Vector2d u = CoreFromPoint(core, 0.7 * d);
        ASSERT_TRUE(u.allFinite()) << CoreName(core) << " " << deg;
        EXPECT_LT((CoreRay(core, u) - d).norm(), 1e-12)
            << CoreName(core) << " at " << deg << " deg";
      }
    }
  }
  // Beyond the pinhole's half space: not finite.
  EXPECT_FALSE(
      CoreFromPoint(CoreProjection::kPinhole, Direction(100 * M_PI / 180, 0.3)).allFinite());
  EXPECT_FALSE(CoreFromPoint(CoreProjection::kStereographic, Eigen::Vector3d::Zero()).allFinite());
}

TEST(CoreProjection, TheJacobianIsTheFiniteDifferenceOfTheCore) {
  const Eigen::Vector3d p(0.3, -0.2, 0.6);
  for (CoreProjection core : kCores) {
    Eigen::Matrix<double, 2, 3> j;
    CoreFromPoint(core, p, &j);
    for (int k = 0; k < 3; ++k) {
      Eigen::Vector3d h = Eigen::Vector3d::Zero();
      h[k] = 1e-6;
      const Eigen::Vector2d numeric =
          (CoreFromPoint(core, p + h) - CoreFromPoint(core, p - h)) / 2e-6;
      EXPECT_LT((j.col(k) - numeric).norm(), 1e-8) << CoreName(core) << " column " << k;
    }
  }
}

TEST(CoreProjection, NamesRoundTrip) {
  for (CoreProjection core : kCores) EXPECT_EQ(CoreFromName(CoreName(core)), core);
  EXPECT_FALSE(CoreFromName("fisheye").has_value());
}

TEST(ViewPose, AppliesTheAngleAxisRotationThenTheTranslation) {
  ViewPose pose;
  pose.rotation = Eigen::Vector3d(0, 0, M_PI / 2);  // 90° about z: x → y
  pose.translation = Eigen::Vector3d(1, 2, 3);
  EXPECT_LT((pose.Apply(Eigen::Vector3d(1, 0, 0)) - Eigen::Vector3d(1, 3, 3)).norm(), 1e-12);
  EXPECT_LT((ViewPose().RotationMatrix() - Eigen::Matrix3d::Identity()).norm(), 1e-15);
}

TEST(ConvexHull, IsTheSmallestConvexPolygonAroundThePoints) {
  std::mt19937 rng(4);
  std::uniform_real_distribution<double> uniform(-10, 10);
  std::vector<Eigen::Vector2d> points;
  for (int i = 0; i < 200; ++i) points.emplace_back(uniform(rng), uniform(rng));
  const std::vector<Eigen::Vector2d> hull = ConvexHull(points);
  ASSERT_GE(hull.size(), 3u);
  // Counter-clockwise and convex: every turn is to the left.
  for (size_t i = 0; i < hull.size(); ++i) {
    const Eigen::Vector2d a = hull[i], b = hull[(i + 1) % hull.size()],
                          c = hull[(i + 2) % hull.size()];
    const Eigen::Vector2d e1 = b - a, e2 = c - b;
    EXPECT_GT(e1.x() * e2.y() - e1.y() * e2.x(), 0);
  }
  // Every point inside (brute force on the edges), and every hull vertex one of the points.
  for (const Eigen::Vector2d& p : points) {
    EXPECT_TRUE(InsideConvexPolygon(hull, p));
    for (size_t i = 0; i < hull.size(); ++i) {
      const Eigen::Vector2d e = hull[(i + 1) % hull.size()] - hull[i], d = p - hull[i];
      EXPECT_GE(e.x() * d.y() - e.y() * d.x(), -1e-9);
    }
  }
  for (const Eigen::Vector2d& v : hull) {
    bool found = false;
    for (const Eigen::Vector2d& p : points) found = found || p == v;
    EXPECT_TRUE(found);
  }
  EXPECT_FALSE(InsideConvexPolygon(hull, Eigen::Vector2d(11, 0)));
}

TEST(CoverageIndex, ContainsWhatSomeHullContains) {
  const std::vector<Eigen::Vector2d> a = {{0, 0}, {10, 0}, {10, 10}, {0, 10}};
  const std::vector<Eigen::Vector2d> b = {{20, 0}, {30, 0}, {25, 8}};
  const CoverageIndex index({a, b});
  EXPECT_TRUE(index.Inside({5, 5}));
  EXPECT_TRUE(index.Inside({25, 4}));
  EXPECT_FALSE(index.Inside({15, 5}));
  EXPECT_FALSE(index.Inside({21, 7}));  // in b's bounding box, outside b
}

}  // namespace
}  // namespace orthocal::model
