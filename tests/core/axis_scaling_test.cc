#include "orthocal/core/axis_scaling.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "orthocal/core/error.h"

namespace orthocal {
namespace {

TEST(AxisScaling, BoundingBoxMapsToUnitInterval) {
  Eigen::MatrixXd points(3, 2);
  points << 0.0, 10.0,  //
      0.264, 20.0,      //
      0.1, 15.0;
  const AxisScaling s = AxisScaling::FromPoints(points);
  EXPECT_DOUBLE_EQ(s.ToUnit(0, 0.0), -1.0);
  EXPECT_DOUBLE_EQ(s.ToUnit(0, 0.264), 1.0);
  EXPECT_DOUBLE_EQ(s.ToUnit(1, 15.0), 0.0);
  EXPECT_DOUBLE_EQ(s.FromUnit(1, s.ToUnit(1, 17.5)), 17.5);
  const Eigen::Vector2d x(0.05, 12.0);
  EXPECT_LT((s.FromUnit(s.ToUnit(x)) - x).norm(), 1e-15);
}

TEST(AxisScaling, SingleValueAxisKeepsUnitHalfRange) {
  Eigen::MatrixXd points(2, 1);
  points << 0.5, 0.5;
  const AxisScaling s = AxisScaling::FromPoints(points);
  EXPECT_EQ(s.half_range()[0], 1.0);
  EXPECT_EQ(s.ToUnit(0, 0.5), 0.0);
}

TEST(AxisScaling, RejectsBadInput) {
  Eigen::MatrixXd bad(1, 2);
  bad << 1.0, std::nan("");
  EXPECT_THROW(AxisScaling::FromPoints(bad), InputError);
  EXPECT_THROW(AxisScaling::FromPoints(Eigen::MatrixXd(0, 2)), InputError);
  EXPECT_THROW(AxisScaling::FromBounds(Eigen::Vector2d(1, 0), Eigen::Vector2d(0, 1)), InputError);
  try {
    AxisScaling::FromCenterAndHalfRange(Eigen::Vector2d(0, 0), Eigen::Vector2d(1, 0));
    FAIL();
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(), ::testing::HasSubstr(
                              "axis 2 needs a finite center and a finite, positive half_range"));
  }
}

}  // namespace
}  // namespace orthocal
