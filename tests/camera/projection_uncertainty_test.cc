// The predicted projection uncertainty against the spread of the error over noise seeds, on the
// issue's set (testdata's wide Brown–Conrady scene, 30 views): the closed form of
// camera_calibration.h is first order, so with the noise small the two must agree.
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include <Eigen/Dense>
#include <gtest/gtest.h>

#include "orthocal/camera/camera_calibration.h"
#include "orthocal/sim/scene.h"
#include "support/truth_detections.h"

namespace orthocal::camera {
namespace {

constexpr double kSigma = 0.03;  // px per component, as the docs' figures
constexpr int kSeeds = 50;

sim::Scene WideScene() {
  return sim::LoadScene(std::string(ORTHOCAL_SOURCE_DIR) + "/testdata/scenes/wide_brown_30.json");
}

// The lens the search picks on this set, fixed so that every seed fits the same model.
CameraCalibrationOptions Fixed() {
  CameraCalibrationOptions o;
  o.core = model::CoreProjection::kPinhole;
  o.degree = 2;
  o.radial_degree = 5;
  o.level_degree = 0;
  o.outlier_sigma = 0;
  return o;
}

// The frame's centre and four points 24 px in from its corners.
std::vector<Eigen::Vector2d> Probes(const sim::CameraModel& c) {
  const double w = c.width - 1, h = c.height - 1, e = 24;
  return {{0.5 * w, 0.5 * h}, {e, e}, {w - e, e}, {e, h - e}, {w - e, h - e}};
}

TEST(ProjectionUncertainty, MatchesTheSpreadOverFiftyNoiseSeeds) {
  const sim::Scene scene = WideScene();
  const std::vector<Eigen::Vector2d> probes = Probes(scene.camera);
  std::vector<Eigen::Vector3d> rays;
  for (const Eigen::Vector2d& p : probes) rays.push_back(scene.camera.Unproject(p)->normalized());
  std::vector<std::vector<Eigen::Vector2d>> projected(probes.size());
  std::vector<double> predicted(probes.size(), 0.0);  // mean predicted variance per component
  for (int seed = 1; seed <= kSeeds; ++seed) {
    const CameraCalibration c =
        CalibrateCamera(TruthDetections(scene, kSigma, 1000 + seed), Fixed());
    ASSERT_TRUE(c.uncertainty);
    for (size_t i = 0; i < probes.size(); ++i) {
      const auto p = c.model.Project(rays[i], c.model.DefaultLevel());
      ASSERT_TRUE(p);
      projected[i].push_back(*p);
      const Eigen::Vector2d u = model::CoreFromPoint(c.model.core, rays[i]);
      predicted[i] += 0.5 * c.uncertainty->AtU(u, c.model.DefaultLevel()).trace() / kSeeds;
    }
  }
  for (size_t i = 0; i < probes.size(); ++i) {
    Eigen::Vector2d mean = Eigen::Vector2d::Zero();
    for (const Eigen::Vector2d& p : projected[i]) mean += p / kSeeds;
    double spread = 0;
    for (const Eigen::Vector2d& p : projected[i])
      spread += (p - mean).squaredNorm() / (2.0 * (kSeeds - 1));
    const double ratio = std::sqrt(predicted[i] / spread);
    std::printf(
        "pixel (%5.1f, %5.1f): predicted %.4f px, spread over %d seeds %.4f px, ratio %.3f\n",
        probes[i].x(), probes[i].y(), std::sqrt(predicted[i]), kSeeds, std::sqrt(spread), ratio);
    EXPECT_GT(ratio, 0.75) << i;
    EXPECT_LT(ratio, 1.25) << i;
  }
}

TEST(ProjectionUncertainty, AnEmptyCornerOfTheFrameShowsAsUncertain) {
  const sim::Scene scene = WideScene();
  detect::ManifestDetection all = TruthDetections(scene, kSigma, 7);
  // Leave out every view that reaches within 300 px of the top-left corner.
  detect::ManifestDetection some = all;
  some.captures.clear();
  for (const auto& capture : all.captures) {
    bool near = false;
    for (const auto& corner : capture.detection.corners)
      near = near || std::hypot(corner.pixel_x, corner.pixel_y) < 300;
    if (!near) some.captures.push_back(capture);
  }
  ASSERT_GT(some.captures.size(), 15u);
  ASSERT_LT(some.captures.size(), all.captures.size());
  // A lens with every term to degree 4 (what a less symmetric lens needs) and radial terms to 5:
  // beyond the views it is free to bend, and the map must say so.
  CameraCalibrationOptions options = Fixed();
  options.degree = 4;
  const CameraCalibration full = CalibrateCamera(all, options),
                          partial = CalibrateCamera(some, options);
  std::printf("%zu of %zu views kept\n", some.captures.size(), all.captures.size());
  const double level = full.model.DefaultLevel();
  const Eigen::Vector2d centre(479.5, 359.5), corner(24, 24), opposite(935, 695);
  const double full_corner = *full.uncertainty->SigmaAt(full.model, corner, level);
  const double partial_corner = *partial.uncertainty->SigmaAt(partial.model, corner, level);
  const double partial_centre = *partial.uncertainty->SigmaAt(partial.model, centre, level);
  const double partial_opposite = *partial.uncertainty->SigmaAt(partial.model, opposite, level);
  std::printf(
      "top-left corner: %.4f px with every view, %.4f px without the views near it (centre %.4f, "
      "opposite corner %.4f)\n",
      full_corner, partial_corner, partial_centre, partial_opposite);
  EXPECT_GT(partial_corner, 2 * full_corner);
  EXPECT_GT(partial_corner, 5 * partial_centre);
  EXPECT_GT(partial_corner, 1.4 * partial_opposite);  // the far corner keeps some of its views
}

}  // namespace
}  // namespace orthocal::camera
