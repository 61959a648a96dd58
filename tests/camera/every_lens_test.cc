// orthocal's own start (src/camera/radial_start.h) and the whole calibration on every kind of lens,
// from a long lens to fisheyes of 190° and 200° (equidistant and stereographic truths, corners
// past 90° from the axis), against the simulator's truth; and bad corners dropped without
// dropping their view.

#include <cmath>
#include <cstdio>
#include <ostream>
#include <random>
#include <set>
#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include "lens_problem.h"
#include "orthocal/camera/camera_calibration.h"
#include "orthocal/sim/ground_truth.h"
#include "orthocal/sim/scene.h"
#include "radial_start.h"
#include "support/camera_truth.h"
#include "support/truth_detections.h"

namespace orthocal::camera {
namespace {

constexpr double kNoise = 0.02;  // px per component

struct Lens {
  std::string name;
  std::string camera;     // the scene's "camera"
  std::string generator;  // the pose generator's limits
  double widest_deg;      // the widest ray the views must reach
};

void PrintTo(const Lens& lens, std::ostream* os) { *os << lens.name; }

// Seeds and sizes of their own: no figure of docs/ is measured on these.
std::vector<Lens> Lenses() {
  return {
      {"long", R"("width": 1920, "height": 1080, "fx": 3100, "fy": 3101, "cx": 968.4,
                  "cy": 533.9, "model": "brown_conrady", "k1": -0.09, "k2": 0.2)",
       R"("distance": [0.9, 1.5], "max_tilt_deg": 40, "in_view": 1.0)", 15},
      {"wide", R"("width": 800, "height": 600, "fx": 380, "fy": 381.5, "cx": 402.3, "cy": 297.1,
                  "model": "brown_conrady", "k1": -0.28, "k2": 0.07, "p1": 0.0005,
                  "p2": -0.0004)",
       R"("distance": [0.22, 0.4], "max_tilt_deg": 45, "in_view": 0.8)", 40},
      {"fisheye_190", R"("width": 900, "height": 900, "fx": 262, "fy": 262.3, "cx": 452.1,
                         "cy": 447.6, "model": "kannala_brandt", "k1": 0.012, "k2": -0.004,
                         "k3": 0.0006, "max_angle_deg": 96)",
       R"("distance": [0.16, 0.34], "max_tilt_deg": 40, "in_view": 0.6,
          "facing": "line_of_sight")",
       92},
      {"stereographic_200", R"("width": 900, "height": 900, "fx": 186, "fy": 186.2,
                               "cx": 449.3, "cy": 451.8, "model": "stereographic",
                               "k1": -0.01, "k2": 0.002, "max_angle_deg": 101)",
       R"("distance": [0.16, 0.34], "max_tilt_deg": 40, "in_view": 0.6,
          "facing": "line_of_sight")",
       95},
  };
}

sim::Scene SceneOf(const Lens& lens, int views, int seed) {
  const std::string json = R"({"type": "camera",
    "target": {"type": "aprilgrid", "family": "tag36h11", "rows": 6, "cols": 6, "tag_size": 0.04,
               "tag_spacing": 0.3, "border_bits": 2, "corner_squares": true},
    "camera": {)" + lens.camera +
                           R"(},
    "pose_generator": {"count": )" +
                           std::to_string(views) +
                           R"(, "max_roll_deg": 15, "margin_px": 6, "seed": )" +
                           std::to_string(seed) + ", " + lens.generator + R"(},
    "levels": [1.0]})";
  return sim::ParseScene(json, lens.name, ".");
}

std::vector<ViewCorners> CornersOf(const detect::ManifestDetection& d) {
  std::vector<ViewCorners> out;
  for (const BoardView& v : ViewsOf(d)) out.push_back(v.Used());
  return out;
}

double AngleDeg(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  return Eigen::AngleAxisd(a.transpose() * b).angle() * 180 / M_PI;
}

class EveryLens : public ::testing::TestWithParam<Lens> {};

TEST_P(EveryLens, TheRadialStartFindsThePosesAndTheAxis) {
  const Lens& lens = GetParam();
  const sim::Scene scene = SceneOf(lens, 16, 41);
  const detect::ManifestDetection d = TruthDetections(scene, kNoise, 5);
  const RadialStart s = StartFromRadialModel(CornersOf(d), scene.camera.width, scene.camera.height);
  EXPECT_GE(s.widest * 180 / M_PI, lens.widest_deg) << lens.name;
  // Its own model is only radial (no decentring): within a pixel of the corners everywhere.
  EXPECT_LT(s.rms, 0.5) << lens.name;
  EXPECT_LT((s.centre - Eigen::Vector2d(scene.camera.cx, scene.camera.cy)).norm(), 3.0)
      << lens.name;
  ASSERT_EQ(s.poses.size(), scene.views.size());
  for (size_t v = 0; v < scene.views.size(); ++v) {
    const sim::CameraTruth truth(sim::SceneForView(scene, static_cast<int>(v)));
    EXPECT_LT(AngleDeg(s.poses[v].RotationMatrix(), truth.rotation()), 0.5)
        << lens.name << " view " << v;
    EXPECT_LT((s.poses[v].translation - truth.translation()).norm(),
              0.01 * truth.translation().norm())
        << lens.name << " view " << v;
  }
}

TEST_P(EveryLens, TheCalibrationFromItsOwnStartIsTheTruth) {
  const Lens& lens = GetParam();
  const sim::Scene scene = SceneOf(lens, 20, 43);
  const CameraCalibration c = CalibrateCamera(TruthDetections(scene, kNoise, 6));
  EXPECT_EQ(c.model.summary.initialisation, "orthocal-radial") << lens.name;
  for (const model::CameraView& v : c.model.views)
    EXPECT_FALSE(v.excluded) << lens.name << " view " << v.id << ": " << v.note;
  const TruthError e = ProjectionErrorAgainstTruth(c.model, scene.camera);
  EXPECT_GT(e.points, 1000) << lens.name;
  // Corner noise of 0.02 px over 20 views of 144 corners: the error left is a fraction of it,
  // about what the projection uncertainty predicts (per component; the error is Euclidean).
  ASSERT_TRUE(c.uncertainty);
  double sum2 = 0;
  int n = 0;
  for (double y = 8; y < scene.camera.height; y += 16) {
    for (double x = 8; x < scene.camera.width; x += 16) {
      if (!c.model.Covered({x, y})) continue;
      const auto sigma = c.uncertainty->SigmaAt(c.model, {x, y}, 1.0);
      if (sigma) sum2 += 2 * *sigma * *sigma, ++n;  // Euclidean, as the error
    }
  }
  ASSERT_GT(n, 100);
  const double predicted = std::sqrt(sum2 / n);
  std::printf("%s: %.4f px RMS from the truth, %.4f px predicted over the covered frame\n",
              lens.name.c_str(), e.rms, predicted);
  EXPECT_LT(e.rms, 0.03) << lens.name;
  EXPECT_LT(e.rms, 2.0 * predicted) << lens.name;
  EXPECT_LT(c.model.summary.iterations, 10) << lens.name;
}

INSTANTIATE_TEST_SUITE_P(Lenses, EveryLens, ::testing::ValuesIn(Lenses()),
                         [](const ::testing::TestParamInfo<Lens>& p) { return p.param.name; });

// Three corners of one view 5-10 px off (a tag cut by the frame's edge, a reflection): those
// corners go, their view stays, and no other view is lost.
TEST(EveryLensOutliers, ThreeBadCornersGoAndTheirViewStays) {
  const sim::Scene scene = SceneOf(Lenses()[2], 20, 47);
  detect::ManifestDetection d = TruthDetections(scene, kNoise, 7);
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> size(5.0, 10.0), direction(0, 2 * M_PI);
  std::vector<std::pair<int, int>> moved;  // (tag, corner)
  for (detect::CaptureDetection& capture : d.captures) {
    if (capture.pose != "9") continue;
    for (size_t k : {3u, 40u, 101u}) {
      detect::DetectedCorner& corner = capture.detection.corners[k];
      const double r = size(rng), a = direction(rng);
      corner.pixel_x += r * std::cos(a), corner.pixel_y += r * std::sin(a);
      moved.push_back({corner.tag_id, corner.corner});
    }
  }
  ASSERT_EQ(moved.size(), 3u);
  const CameraCalibration c = CalibrateCamera(d);
  for (const model::CameraView& v : c.model.views)
    EXPECT_FALSE(v.excluded) << "view " << v.id << ": " << v.note;
  std::set<std::pair<int, int>> excluded;
  for (const model::Outlier& o : c.model.outliers)
    if (o.image.find("view_9_") == 0) excluded.insert({o.tag_id, o.corner});
  for (const auto& m : moved)
    EXPECT_TRUE(excluded.count(m)) << "tag " << m.first << " corner " << m.second;
  // Nothing else of that view, and few corners anywhere (6 sigma: noise alone gives none).
  EXPECT_EQ(excluded.size(), 3u);
  EXPECT_LE(c.model.outliers.size(), 6u);
  EXPECT_LT(ProjectionErrorAgainstTruth(c.model, scene.camera).rms, 0.01);
}

}  // namespace
}  // namespace orthocal::camera
