#include "orthocal/classical/opencv_camera.h"

#include <cmath>

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include "orthocal/core/error.h"
#include "orthocal/sim/camera_model.h"

namespace orthocal::classical {
namespace {

// Views of a 9 × 6 board (25 mm) through the simulator's own camera model: the truth comes from
// orthocal's projection code, not OpenCV's.
std::vector<View> SimulatedViews(const sim::CameraModel& camera, int count) {
  std::vector<View> views;
  for (int v = 0; v < count; ++v) {
    const double ax = 0.35 * std::sin(1.3 * v + 0.4), ay = 0.4 * std::cos(0.9 * v + 0.2),
                 az = 0.1 * v;
    const Eigen::Matrix3d r = (Eigen::AngleAxisd(az, Eigen::Vector3d::UnitZ()) *
                               Eigen::AngleAxisd(ay, Eigen::Vector3d::UnitY()) *
                               Eigen::AngleAxisd(ax, Eigen::Vector3d::UnitX()))
                                  .toRotationMatrix();
    const Eigen::Vector3d t(-0.1 + 0.01 * v, -0.06 + 0.005 * v, 0.45 + 0.02 * v);
    View view;
    for (int row = 0; row < 6; ++row) {
      for (int col = 0; col < 9; ++col) {
        const Eigen::Vector2d b(0.025 * col, 0.025 * row);
        const auto p = camera.Project(r * Eigen::Vector3d(b.x(), b.y(), 0.0) + t);
        if (!p || p->x() < 0 || p->y() < 0 || p->x() > camera.width - 1 ||
            p->y() > camera.height - 1)
          continue;
        view.board.push_back(b);
        view.pixel.push_back(*p);
      }
    }
    views.push_back(view);
  }
  return views;
}

sim::CameraModel Brown() {
  sim::CameraModel c;
  c.width = 640, c.height = 480, c.fx = 530, c.fy = 530, c.cx = 330.5, c.cy = 242.25;
  c.distortion = sim::CameraModel::Distortion::kBrownConrady;
  c.k1 = -0.27, c.k2 = 0.08, c.p1 = 0.0008, c.p2 = -0.0004;
  return c;
}

TEST(OpenCvCamera, SeveralViewsRecoverTheSimulatorsBrownConradyCamera) {
  const sim::CameraModel truth = Brown();
  const CameraFit fit = FitCamera(model::ClassicalModel::kBrown5, SimulatedViews(truth, 10),
                                  truth.width, truth.height);
  EXPECT_LT(fit.rms, 1e-3);
  EXPECT_NEAR(fit.fx, truth.fx, 0.05);
  EXPECT_NEAR(fit.fy, truth.fy, 0.05);
  EXPECT_NEAR(fit.cx, truth.cx, 0.05);
  EXPECT_NEAR(fit.cy, truth.cy, 0.05);
  ASSERT_EQ(fit.dist.size(), 5u);
  EXPECT_NEAR(fit.dist[0], truth.k1, 1e-3);
  EXPECT_NEAR(fit.dist[2], truth.p1, 1e-5);
  // 3 intrinsics (fx = fy), 5 coefficients, 6 per view.
  EXPECT_EQ(fit.params, 3 + 5 + 6 * 10);
}

TEST(OpenCvCamera, EveryModelFitsAndProjectsLikeTheSimulator) {
  const sim::CameraModel truth = Brown();
  const std::vector<View> views = SimulatedViews(truth, 8);
  for (model::ClassicalModel m : AllCameraModels()) {
    const CameraFit fit = FitCamera(m, views, truth.width, truth.height);
    const std::vector<Eigen::Vector2d> p = Project(fit, 3, views[3].board);
    double worst = 0;
    for (size_t i = 0; i < p.size(); ++i)
      worst = std::max(worst, (p[i] - views[3].pixel[i]).norm());
    // The fisheye model is not the simulator's: it only approximates.
    EXPECT_LT(worst, m == model::ClassicalModel::kFisheye4 ? 1.0 : 0.01)
        << model::ClassicalModelName(m);
    EXPECT_EQ(fit.rms <= (m == model::ClassicalModel::kFisheye4 ? 1.0 : 0.005), true)
        << model::ClassicalModelName(m) << " " << fit.rms;
  }
}

TEST(OpenCvCamera, OneViewPredictsBoardPointsItWasNotFittedTo) {
  sim::CameraModel truth = Brown();
  truth.cx = 319.5, truth.cy = 239.5;  // one view: the principal point is fixed at the centre
  const View all = SimulatedViews(truth, 2)[1];
  View train, held;
  for (size_t i = 0; i < all.board.size(); ++i) {
    View& v = i % 4 == 1 ? held : train;
    v.board.push_back(all.board[i]);
    v.pixel.push_back(all.pixel[i]);
  }
  const CameraFit fit =
      FitCamera(model::ClassicalModel::kBrown5, {train}, truth.width, truth.height);
  EXPECT_EQ(fit.params, 1 + 5 + 6);
  const std::vector<Eigen::Vector2d> p = Project(fit, 0, held.board);
  for (size_t i = 0; i < p.size(); ++i) EXPECT_LT((p[i] - held.pixel[i]).norm(), 0.02);
}

TEST(OpenCvCamera, TooFewCornersIsAnInputError) {
  View v;
  v.board = {{0, 0}, {1, 0}, {0, 1}};
  v.pixel = {{1, 1}, {2, 1}, {1, 2}};
  EXPECT_THROW(FitCamera(model::ClassicalModel::kBrown5, {v}, 640, 480), InputError);
}

}  // namespace
}  // namespace orthocal::classical
