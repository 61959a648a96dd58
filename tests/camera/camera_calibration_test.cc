#include "orthocal/camera/camera_calibration.h"

#include <cmath>
#include <cstdio>
#include <fstream>
#include <string>

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include "orthocal/classical/opencv_camera.h"
#include "orthocal/core/error.h"
#include "orthocal/model/calibration_file.h"
#include "orthocal/sim/scene.h"
#include "support/brown_scene.h"
#include "support/camera_truth.h"
#include "support/truth_detections.h"

namespace orthocal::camera {
namespace {

// Scenes of their own (seeds and view counts that no accuracy figure of docs/ uses), at the
// simulator's truth: a wide Brown–Conrady lens and a Kannala–Brandt fisheye.
const char* kTarget = R"("target": {"type": "aprilgrid", "family": "tag36h11", "rows": 5, "cols": 5,
             "tag_size": 0.04, "tag_spacing": 0.3, "border_bits": 2, "corner_squares": true},)";

sim::Scene BrownScene(int views, int seed) {
  return sim::ParseScene(BrownSceneJson(views, seed), "brown", ".");
}

sim::Scene FisheyeScene(int views, int seed) {
  return sim::ParseScene(std::string(R"({"type": "camera", )") + kTarget + R"(
    "camera": {"width": 720, "height": 600, "fx": 260.0, "fy": 260.4, "cx": 361.0, "cy": 299.4,
               "model": "kannala_brandt", "k1": 0.03, "k2": -0.012, "k3": 0.003, "k4": -0.0008},
    "pose_generator": {"count": )" +
                             std::to_string(views) +
                             R"(, "distance": [0.2, 0.4], "max_tilt_deg": 45,
                       "max_roll_deg": 12, "margin_px": 8, "in_view": 1.0, "seed": )" +
                             std::to_string(seed) + R"(},
    "levels": [1.0]})",
                         "fisheye", ".");
}

CameraCalibrationOptions Fixed(model::CoreProjection core, int degree, int radial) {
  CameraCalibrationOptions o;
  o.core = core;
  o.degree = degree;
  o.radial_degree = radial;
  o.level_degree = 0;
  return o;
}

// |A's pixel − B's pixel| for the same ray, over a grid of A's covered frame: the distance
// between two calibrations of one camera under the same gauge.
double ProjectionDistanceMax(const model::CameraModel& a, const model::CameraModel& b) {
  double worst = 0;
  int compared = 0;
  for (double y = 4; y < a.height; y += 16) {
    for (double x = 4; x < a.width; x += 16) {
      const Eigen::Vector2d p(x, y);
      if (!a.Covered(p)) continue;
      const auto ray = a.Unproject(p, 1.0);
      if (!ray) return INFINITY;
      const auto q = b.Project(*ray, 1.0);
      if (!q) return INFINITY;
      worst = std::max(worst, (*q - p).norm());
      ++compared;
    }
  }
  return compared > 100 ? worst : INFINITY;
}

TEST(CameraCalibration, ABrownConradyLensIsExactInThePinholeCore) {
  // Brown–Conrady is a polynomial of u = (x/z, y/z): total degree 3 (the tangential terms) and
  // radial terms to degree 5. Noise-free corners must give the truth to rounding.
  const sim::Scene scene = BrownScene(10, 101);
  const CameraCalibration c =
      CalibrateCamera(TruthDetections(scene), Fixed(model::CoreProjection::kPinhole, 3, 5));
  EXPECT_EQ(c.model.core, model::CoreProjection::kPinhole);
  EXPECT_LT(c.model.summary.rms, 1e-5);
  const TruthError e = ProjectionErrorAgainstTruth(c.model, scene.camera);
  EXPECT_GT(e.points, 1000);
  EXPECT_LT(e.rms, 1e-5) << "max " << e.max;
  // One degree too few radially is visibly wrong: the test can tell a right model from a wrong one.
  const CameraCalibration low =
      CalibrateCamera(TruthDetections(scene), Fixed(model::CoreProjection::kPinhole, 3, 3));
  EXPECT_GT(ProjectionErrorAgainstTruth(low.model, scene.camera).rms, 100 * e.rms + 1e-4);
}

TEST(CameraCalibration, AKannalaBrandtFisheyeIsExactInTheEquidistantCore) {
  // Kannala–Brandt is θ_d = θ (1 + k1 θ² + … + k4 θ⁸) along the ray's azimuth: in the equidistant
  // core u = θ (cos φ, sin φ), an odd radial polynomial of degree 9.
  const sim::Scene scene = FisheyeScene(10, 102);
  const CameraCalibration c =
      CalibrateCamera(TruthDetections(scene), Fixed(model::CoreProjection::kEquidistant, 1, 9));
  const TruthError e = ProjectionErrorAgainstTruth(c.model, scene.camera);
  EXPECT_GT(e.points, 1000);
  EXPECT_LT(e.rms, 1e-5) << "max " << e.max;
  // The axis found: the principal point is the truth's, wherever OpenCV's start put it.
  EXPECT_LT((c.model.principal_point - Eigen::Vector2d(scene.camera.cx, scene.camera.cy)).norm(),
            1e-4);
  // Unprojection: Newton on P from the inverse polynomial, exact over the covered frame.
  EXPECT_LT(c.model.summary.newton_max, 1e-6);
  EXPECT_LT(c.model.summary.round_trip_max, 0.5);
}

// OpenCV's fit of the simulator's own model family to the same corners, measured against the
// truth over the frame that `calibration` covers: the error the view geometry and the noise
// leave to any estimator of the right model.
TruthError OpenCvTruthError(model::ClassicalModel kind, const detect::ManifestDetection& d,
                            const sim::Scene& scene, const model::CameraModel& calibration) {
  using classical::CameraFit;
  using classical::View;
  std::vector<View> views;
  for (const detect::CaptureDetection& capture : d.captures) {
    View v;
    for (const detect::DetectedCorner& k : capture.detection.corners) {
      v.board.emplace_back(k.board_x, k.board_y);
      v.pixel.emplace_back(k.pixel_x, k.pixel_y);
    }
    views.push_back(v);
  }
  classical::FitCameraOptions options;
  options.fix_aspect_ratio = false;
  options.max_iterations = 1000;
  const CameraFit fit =
      classical::FitCamera(kind, views, scene.camera.width, scene.camera.height, options);
  const model::CoverageIndex coverage = model::CoverageIndex::OfViews(calibration.views);
  return ProjectionErrorAgainstTruth(
      [&](const Eigen::Vector3d& p) -> std::optional<Eigen::Vector2d> {
        return classical::ProjectWithPose(fit, {0, 0, 0, 0, 0, 0}, {p})[0];
      },
      [&](const Eigen::Vector2d& p) { return coverage.Inside(p); }, scene.camera);
}

TEST(CameraCalibration, TheSearchPicksThePinholeCoreAndTheTruthForABrownConradyLens) {
  const sim::Scene scene = BrownScene(20, 103);
  const double sigma = 0.05;
  const detect::ManifestDetection d = TruthDetections(scene, sigma, 5);
  const CameraCalibration c = CalibrateCamera(d);
  EXPECT_EQ(c.model.core, model::CoreProjection::kPinhole);
  EXPECT_FALSE(c.trials.empty());
  // Residuals and held-out views at the noise (two components of σ each), the noise estimated.
  EXPECT_NEAR(c.model.summary.rms, sigma * std::sqrt(2.0), 0.15 * sigma * std::sqrt(2.0));
  EXPECT_GT(c.model.summary.view_cv_rms, c.model.summary.rms);
  EXPECT_LT(c.model.summary.view_cv_rms, 1.15 * sigma * std::sqrt(2.0));
  ASSERT_TRUE(c.model.summary.noise_sigma.has_value());
  EXPECT_NEAR(*c.model.summary.noise_sigma, sigma, 0.1 * sigma);
  // Against the truth: as close as OpenCV's fit of Brown–Conrady itself, the lens's own model.
  const TruthError e = ProjectionErrorAgainstTruth(c.model, scene.camera);
  const TruthError own = OpenCvTruthError(model::ClassicalModel::kBrown5, d, scene, c.model);
  EXPECT_LT(e.rms, 1.25 * own.rms) << "max " << e.max << ", OpenCV's Brown-Conrady " << own.rms;
  EXPECT_TRUE(c.model.outliers.empty());
  for (const model::CameraView& v : c.model.views) EXPECT_FALSE(v.excluded) << v.id;
}

TEST(CameraCalibration, TheSearchKeepsAFisheyeOutOfThePinholeCore) {
  const sim::Scene scene = FisheyeScene(16, 104);
  const double sigma = 0.03;
  const detect::ManifestDetection d = TruthDetections(scene, sigma, 6);
  const CameraCalibration c = CalibrateCamera(d);
  EXPECT_NE(c.model.core, model::CoreProjection::kPinhole);
  const TruthError e = ProjectionErrorAgainstTruth(c.model, scene.camera);
  // cv::fisheye is the simulator's own model with 8 parameters; the search may take another
  // core or a few more terms than that, which costs some of the noise's propagation. (From
  // orthocal's own start it takes the stereographic core at degree 1 + r9, 7 terms, within
  // 0.25 % of the equidistant 1 + r11 in held-out views: 1.9 times cv::fisheye's error here,
  // 0.014 px against 0.007; from OpenCV's start the equidistant core, 1.3 times.)
  const TruthError own = OpenCvTruthError(model::ClassicalModel::kFisheye4, d, scene, c.model);
  EXPECT_LT(e.rms, 2.0 * own.rms) << "max " << e.max << ", cv::fisheye " << own.rms;
  EXPECT_LT(e.rms, 0.02);
}

TEST(CameraCalibration, ARotatedAndRescaledStartConvergesToTheSameProjection) {
  const sim::Scene scene = BrownScene(10, 105);
  const detect::ManifestDetection d = TruthDetections(scene, 0.05, 7);
  const CameraCalibrationOptions options = Fixed(model::CoreProjection::kPinhole, 3, 5);
  const CameraCalibration reference = CalibrateCamera(d, options);
  // Every start pose turned by 3° about a common axis (the camera frame rotated) and its
  // translation scaled by 1.15 (the board's scale wrong): both are gauge directions that the
  // constraints on P and the board's known size must bring back.
  CameraCalibrationOptions moved = options;
  const Eigen::Matrix3d turn =
      Eigen::AngleAxisd(3.0 * M_PI / 180, Eigen::Vector3d(0.3, -0.5, 0.8).normalized())
          .toRotationMatrix();
  std::vector<model::ViewPose> start;
  for (const model::CameraView& v : reference.model.views) {
    model::ViewPose p;
    const Eigen::AngleAxisd r(turn * v.camera_from_board.RotationMatrix());
    p.rotation = r.angle() * r.axis();
    p.translation = 1.15 * (turn * v.camera_from_board.translation);
    start.push_back(p);
  }
  moved.start_poses = start;
  moved.start_principal_point = reference.model.principal_point;
  const CameraCalibration c = CalibrateCamera(d, moved);
  EXPECT_LT(ProjectionDistanceMax(reference.model, c.model), 1e-4);
  ASSERT_EQ(c.model.views.size(), reference.model.views.size());
  for (size_t i = 0; i < c.model.views.size(); ++i) {
    EXPECT_LT((c.model.views[i].camera_from_board.translation -
               reference.model.views[i].camera_from_board.translation)
                  .norm(),
              1e-6);
  }
}

TEST(CameraCalibration, TheJointCeresRefinementAgreesWithTheAlternation) {
  const sim::Scene scene = BrownScene(8, 106);
  CameraCalibrationOptions options = Fixed(model::CoreProjection::kPinhole, 3, 5);
  options.crosscheck = true;
  const CameraCalibration c = CalibrateCamera(TruthDetections(scene, 0.05, 8), options);
  ASSERT_TRUE(c.joint.has_value());
  ASSERT_TRUE(c.model.summary.crosscheck_max.has_value());
  EXPECT_LT(*c.model.summary.crosscheck_max, 1e-3);
  // Recomputed here from the two models.
  EXPECT_LT(ProjectionDistanceMax(c.model, *c.joint), 1e-3);
}

TEST(CameraCalibration, AWrongViewAndAWrongCornerAreReportedAndExcluded) {
  const sim::Scene scene = BrownScene(12, 107);
  detect::ManifestDetection d = TruthDetections(scene, 0.05, 9);
  // View 4: every corner 2 px off at random (another board, a bad detection); view 7, one corner
  // 1.5 px off (30 σ).
  std::mt19937 rng(3);
  std::normal_distribution<double> noise(0.0, 2.0);
  std::string corrupted_view;
  for (detect::CaptureDetection& capture : d.captures) {
    if (capture.pose == "4") {
      corrupted_view = capture.pose;
      for (detect::DetectedCorner& k : capture.detection.corners)
        k.pixel_x += noise(rng), k.pixel_y += noise(rng);
    }
    if (capture.pose == "7") capture.detection.corners[5].pixel_x += 1.5;
  }
  ASSERT_EQ(corrupted_view, "4");
  const CameraCalibration c = CalibrateCamera(d, Fixed(model::CoreProjection::kPinhole, 3, 5));
  int excluded = 0;
  for (const model::CameraView& v : c.model.views) {
    if (v.excluded) {
      ++excluded;
      EXPECT_EQ(v.id, "4");
      EXPECT_NE(v.note.find("excluded"), std::string::npos);
    }
  }
  EXPECT_EQ(excluded, 1);
  ASSERT_EQ(c.model.outliers.size(), 1u);
  const auto& corner7 = d.captures[7].detection.corners[5];
  EXPECT_EQ(c.model.outliers[0].tag_id, corner7.tag_id);
  EXPECT_EQ(c.model.outliers[0].corner, corner7.corner);
  EXPECT_FALSE(c.notes.empty());
  // The rest is still the truth, to well under the noise, and the axis was found despite a start
  // that the wrong view pulled a pixel away.
  EXPECT_NEAR(c.model.summary.rms, 0.05 * std::sqrt(2.0), 0.01);
  EXPECT_LT(ProjectionErrorAgainstTruth(c.model, scene.camera).rms, 0.05);
  EXPECT_LT((c.model.principal_point - Eigen::Vector2d(scene.camera.cx, scene.camera.cy)).norm(),
            0.2);
}

TEST(CameraCalibration, APoseFittedWithTheModelFixedIsTheCalibrationsOwn) {
  const sim::Scene scene = BrownScene(8, 108);
  const detect::ManifestDetection d = TruthDetections(scene, 0.05, 10);
  const CameraCalibration c = CalibrateCamera(d, Fixed(model::CoreProjection::kPinhole, 3, 5));
  const detect::CaptureDetection& capture = d.captures[3];
  std::vector<Eigen::Vector3d> board;
  std::vector<Eigen::Vector2d> pixel;
  std::vector<double> level;
  for (const detect::DetectedCorner& k : capture.detection.corners) {
    board.emplace_back(k.board_x, k.board_y, 0.0);
    pixel.emplace_back(k.pixel_x, k.pixel_y);
    level.push_back(capture.level);
  }
  const model::ViewPose pose = FitPose(c.model, board, pixel, level);
  const model::ViewPose& own = c.model.views[3].camera_from_board;
  EXPECT_LT((pose.translation - own.translation).norm(), 1e-6);
  EXPECT_LT((pose.rotation - own.rotation).norm(), 1e-6);
}

TEST(CameraCalibration, CalibJsonVersionTwoHoldsTheModelExactly) {
  const sim::Scene scene = FisheyeScene(8, 110);
  const detect::ManifestDetection d = TruthDetections(scene, 0.03, 11);
  const CameraCalibration c =
      CalibrateCamera(d, Fixed(model::CoreProjection::kStereographic, 5, 9));
  const std::string text = model::ToJson(c.model);
  // Identical inputs, identical bytes (the views are solved on two threads).
  EXPECT_EQ(
      model::ToJson(CalibrateCamera(d, Fixed(model::CoreProjection::kStereographic, 5, 9)).model),
      text);
  const std::string path = ::testing::TempDir() + "/orthocal_camera_roundtrip.json";
  {
    std::ofstream out(path);
    out << text;
  }
  const model::CalibrationFile file = model::LoadCalibration(path);
  EXPECT_EQ(file.kind(), model::ModelKind::kCamera);
  EXPECT_EQ(file.version, 2);
  const model::CameraModel& m = file.camera();
  EXPECT_EQ(m.core, model::CoreProjection::kStereographic);
  ASSERT_EQ(m.views.size(), c.model.views.size());
  for (double angle : {0.0, 0.4, 0.9, 1.2}) {
    const Eigen::Vector3d p(std::sin(angle) * std::cos(0.6), std::sin(angle) * std::sin(0.6),
                            std::cos(angle));
    const auto a = c.model.Project(p, 1.0), b = m.Project(p, 1.0);
    ASSERT_TRUE(a && b);
    EXPECT_LT((*a - *b).norm(), 1e-9);
    const auto ray = m.Unproject(*b, 1.0);
    ASSERT_TRUE(ray);
    EXPECT_LT((*ray - p).norm(), 1e-9);
  }
  for (size_t v = 0; v < m.views.size(); ++v) {
    EXPECT_EQ(m.views[v].id, c.model.views[v].id);
    EXPECT_LT(
        (m.views[v].camera_from_board.translation - c.model.views[v].camera_from_board.translation)
            .norm(),
        1e-15);
  }
  EXPECT_DOUBLE_EQ(m.summary.view_cv_rms, c.model.summary.view_cv_rms);
  // Written again, the same bytes: nothing is lost on the way through.
  EXPECT_EQ(model::ToJson(m), text);
  // A plane reader refuses it, saying what it is.
  try {
    model::LoadPlaneCalibration(path);
    FAIL() << "a camera model loaded as a plane model";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("camera"), std::string::npos) << e.what();
  }
  std::remove(path.c_str());
}

TEST(CameraCalibration, RefusesOneViewAndABoardThatIsNotFlat) {
  const sim::Scene scene = BrownScene(3, 109);
  detect::ManifestDetection d = TruthDetections(scene);
  detect::ManifestDetection one = d;
  one.captures.resize(1);
  try {
    CalibrateCamera(one);
    FAIL() << "one view calibrated";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("view"), std::string::npos) << e.what();
  }
  d.captures[1].detection.corners[2].board_z = 0.01;
  EXPECT_THROW(CalibrateCamera(d), InputError);
}

}  // namespace
}  // namespace orthocal::camera
