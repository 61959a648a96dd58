// The main job against the simulator's ground truth, on scenes no other test tunes against.
#include "orthocal/plane/calibration.h"

#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>

#include <gtest/gtest.h>

#include "orthocal/core/error.h"
#include "orthocal/detect/capture_manifest.h"
#include "orthocal/detect/manifest_detection.h"
#include "orthocal/io/atomic_file.h"
#include "orthocal/model/calibration_file.h"
#include "orthocal/plane/plane_file.h"
#include "orthocal/sim/ground_truth.h"
#include "orthocal/sim/scene.h"
#include "orthocal/sim/simulate.h"
#include "plane/strong_barrel_scene.h"
#include "support/plane_truth.h"

namespace orthocal::plane {
namespace {

namespace fs = std::filesystem;

struct Simulated {
  sim::Scene scene;
  std::unique_ptr<sim::CameraTruth> truth;
  detect::ManifestDetection detections;
};

Simulated SimulateAndDetect(const std::string& scene_text, const std::string& name) {
  Simulated s;
  s.scene = sim::ParseScene(scene_text, name, ".");
  s.truth = std::make_unique<sim::CameraTruth>(s.scene);
  s.detections = detect::DetectManifest(detect::LoadManifest(CachedSimulation(scene_text, name)));
  return s;
}

class StrongBarrel : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    data_ = new Simulated(SimulateAndDetect(StrongBarrelScene(true, true), "barrel"));
  }
  static void TearDownTestSuite() {
    delete data_;
    data_ = nullptr;
  }
  static Simulated* data_;
};
Simulated* StrongBarrel::data_ = nullptr;

TEST_F(StrongBarrel, GeometryAndBrightnessMeetTheTargets) {
  const Calibration cal = Calibrate(data_->detections);
  const model::PlaneModel m = ModelOf(cal);
  ASSERT_TRUE(m.has_level_inverse());
  const Errors at_levels = Measure(m, *data_->truth, cal.levels);
  const Errors between = Measure(m, *data_->truth, {0.35, 0.45, 0.65, 0.9});
  std::printf(
      "forward %.4f px, round trip %.4f px; brightness at the levels %.3f %% RMS (max %.3f %%), "
      "between them %.3f %% RMS (max %.3f %%)\n",
      at_levels.forward_rms, at_levels.round_trip_rms, 100 * at_levels.brightness_rms,
      100 * at_levels.brightness_max, 100 * between.brightness_rms, 100 * between.brightness_max);
  for (const FittedComponent& c : cal.forward) {
    std::printf("  forward %s degrees %d,%d,%d LOO %.4g\n", c.name.c_str(), c.degrees[0],
                c.degrees[1], c.degrees[2], c.loo_rms);
  }
  for (const FittedComponent& c : cal.inverse) {
    std::printf("  inverse %s degrees %d,%d,%d LOO %.4g\n", c.name.c_str(), c.degrees[0],
                c.degrees[1], c.degrees[2], c.loo_rms);
  }
  // Issue 5's targets.
  EXPECT_LE(at_levels.forward_rms, 0.05);
  EXPECT_LE(at_levels.round_trip_rms, 0.05);
  EXPECT_LE(at_levels.brightness_rms, 0.005);
  EXPECT_LE(between.brightness_rms, 0.005);
}

TEST_F(StrongBarrel, TheFileEvaluatesExactlyAsTheFits) {
  const Calibration cal = Calibrate(data_->detections);
  const fs::path path = fs::temp_directory_path() /
                        ("orthocal_calib_roundtrip_" + std::to_string(::getpid()) + ".json");
  {
    std::FILE* f = std::fopen(path.c_str(), "w");
    const std::string text = ToJson(cal);
    std::fwrite(text.data(), 1, text.size(), f);
    std::fclose(f);
  }
  const model::PlaneModel loaded = model::LoadPlaneCalibration(path.string());
  // Version 1 still, and the general reader says it is a plane model; a camera reader refuses it.
  const model::CalibrationFile any = model::LoadCalibration(path.string());
  EXPECT_EQ(any.kind(), model::ModelKind::kPlane);
  EXPECT_EQ(any.version, 1);
  EXPECT_THROW(model::LoadCameraCalibration(path.string()), InputError);
  fs::remove(path);
  for (double bx : {0.0, 0.13, 0.31}) {
    for (double level : {0.3, 0.77}) {
      const Eigen::Vector3d x(bx, 0.7 * bx + 0.02, level);
      for (size_t c = 0; c < cal.forward.size(); ++c) {
        EXPECT_NEAR(loaded.Forward(x)[c], cal.forward[c].fit.Predict(x.transpose())(0, 0), 1e-9);
      }
      const Eigen::Vector3d z = loaded.Forward(x);
      for (size_t c = 0; c < cal.inverse.size(); ++c) {
        EXPECT_NEAR(loaded.Inverse(z)[c], cal.inverse[c].fit.Predict(z.transpose())(0, 0), 1e-12);
      }
    }
  }
  EXPECT_EQ(loaded.width, 960);
  EXPECT_EQ(loaded.levels.size(), 4u);
}

TEST_F(StrongBarrel, ExplicitDegreesAreHonouredOrRefusedWithTheReason) {
  CalibrationOptions o;
  o.forward_degrees = std::vector<int>{5, 5, 1};
  const Calibration cal = Calibrate(data_->detections, o);
  EXPECT_EQ(cal.forward[0].degrees, (std::vector<int>{5, 5, 1}));
  EXPECT_TRUE(cal.forward[0].trials.empty());
  // 7 tag columns give 14 distinct corner x values: degree 14 cannot be supported.
  o.forward_degrees = std::vector<int>{14, 3, 0};
  try {
    Calibrate(data_->detections, o);
    ADD_FAILURE() << "degree 14 on 14 values was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("cannot support"), std::string::npos) << e.what();
  }
  EXPECT_THROW(ParseDegrees("4,4", "--degrees"), InputError);
  EXPECT_THROW(ParseDegrees("4,x,1", "--degrees"), InputError);
  EXPECT_FALSE(ParseDegrees("auto", "--degrees").has_value());
}

// A spec with the wrong number of columns numbers the tags into the wrong board places: the
// corners then fit no smooth map, and calibrate refuses rather than writing a calibration.
TEST_F(StrongBarrel, AWrongTargetSpecIsRefusedWithTheReason) {
  detect::ManifestDetection d = data_->detections;
  const int cols = d.target.cols, wrong = cols - 1;
  for (detect::CaptureDetection& c : d.captures) {
    for (detect::DetectedCorner& k : c.detection.corners) {
      const int row = k.tag_id / cols, col = k.tag_id % cols;
      // The same corner offset inside its tag, at the tag's place under the wrong layout.
      const double dx = k.board_x - col * d.target.pitch(), dy = k.board_y - row * d.target.pitch();
      k.board_x = (k.tag_id % wrong) * d.target.pitch() + dx;
      k.board_y = (k.tag_id / wrong) * d.target.pitch() + dy;
    }
  }
  try {
    Calibrate(d);
    ADD_FAILURE() << "a wrong layout was calibrated";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("target spec"), std::string::npos) << e.what();
  }
}

TEST_F(StrongBarrel, AMisplacedCornerIsReportedAndExcluded) {
  detect::ManifestDetection d = data_->detections;
  detect::DetectedCorner& bad = d.captures[1].detection.corners[37];
  bad.pixel_x += 2.5;
  const Calibration cal = Calibrate(d);
  bool found = false;
  for (const Outlier& o : cal.outliers) {
    found = found || (o.component == "pixel_x" && o.tag_id == bad.tag_id &&
                      o.corner == bad.corner && o.image == d.captures[1].image);
  }
  EXPECT_TRUE(found);
  // Excluded, the fit is as good as without the fault.
  const Errors e = Measure(ModelOf(cal), *data_->truth, cal.levels);
  EXPECT_LE(e.forward_rms, 0.05);
  CalibrationOptions keep;
  keep.outlier_sigma = 0;
  EXPECT_TRUE(Calibrate(d, keep).outliers.empty());
}

// A simulated set calibrated and measured at its levels, its brightness from `source`.
Errors CalibrateAndMeasure(const Simulated& s, const std::string& source, const char* what) {
  const Calibration cal = Calibrate(s.detections);
  EXPECT_EQ(cal.intensity_source, source);
  const model::PlaneModel m = ModelOf(cal);
  EXPECT_TRUE(m.has_level_inverse());
  const Errors e = Measure(m, *s.truth, cal.levels);
  std::printf("%s: forward %.4f px, brightness %.3f %% RMS (max %.3f %%)\n", what, e.forward_rms,
              100 * e.brightness_rms, 100 * e.brightness_max);
  return e;
}

TEST(Calibration, WithoutFlatsTheWhiteGapsGiveTheBrightness) {
  const Errors e = CalibrateAndMeasure(SimulateAndDetect(StrongBarrelScene(false, true), "noflats"),
                                       "white_gaps", "without flats");
  EXPECT_LE(e.forward_rms, 0.05);
  // Measured 1.1 % RMS: the gaps sit between the corners, with blur from the tags beside them.
  EXPECT_LE(e.brightness_rms, 0.03);
}

// Issue 26's one-pose scene (testdata/scenes/one_pose_wide.json): a wide lens at 1280 × 960,
// k1 −0.27, a Kalibr 6 × 8 grid, five levels with two repeats, flats and a dark frame, gamma 2.2,
// 8-bit with shot noise, vignetting to 45 %. The corners' intensities come from the flats; with
// a 5 × 5 median each carried about 1.7 DN of shot noise and the level was at 0.76 % against
// the truth; the 15 × 15 trimmed mean brings it to 0.19 %.
TEST(Calibration, OnePoseRecoversTheLevelWithinHalfAPercent) {
  const std::string text =
      io::ReadFile(std::string(ORTHOCAL_SOURCE_DIR) + "/testdata/scenes/one_pose_wide.json");
  const Errors e =
      CalibrateAndMeasure(SimulateAndDetect(text, "one_pose_wide"), "flat", "one pose, wide lens");
  EXPECT_LE(e.brightness_rms, 0.005);  // the issue's target
  EXPECT_LE(e.forward_rms, 0.1);
}

// Noise-free, the error is the polynomial's alone. Leave-one-tag-out chooses among tensor and
// board-total-degree sets; its choice must be within 20 % of the truly best diagonal tensor set
// by the truth.
TEST(Calibration, LeaveOneTagOutPicksDegreesNearlyAsGoodAsTheBest) {
  const Simulated s = SimulateAndDetect(StrongBarrelScene(true, false), "noisefree");
  const Calibration automatic = Calibrate(s.detections);
  int best_degree = 0;
  double best = 1e300;
  for (int d = 2; d <= 8; ++d) {
    CalibrationOptions o;
    o.forward_degrees = std::vector<int>{d, d, 0};
    const double e = Measure(ModelOf(Calibrate(s.detections, o)), *s.truth, {1.0}).forward_rms;
    std::printf("degree %d,%d,0: truth error %.4f px\n", d, d, e);
    if (e < best) best = e, best_degree = d;
  }
  const double chosen = Measure(ModelOf(automatic), *s.truth, {1.0}).forward_rms;
  std::printf(
      "auto chose %s / %s: truth error %.4f px; the best diagonal tensor degree by the truth is %d "
      "(%.4f px)\n",
      DegreesLabel(automatic.forward[0].degrees, automatic.forward[0].board_total).c_str(),
      DegreesLabel(automatic.forward[1].degrees, automatic.forward[1].board_total).c_str(), chosen,
      best_degree, best);
  EXPECT_LE(chosen, 1.2 * best);
}

TEST(Calibration, OneImageIsATwoDimensionalLattice) {
  std::string text = StrongBarrelScene(true, true);
  const std::string levels = R"("levels": [0.3, 0.55, 0.8, 1.0])";
  text.replace(text.find(levels), levels.size(), R"("levels": [1.0])");
  const Simulated s = SimulateAndDetect(text, "single");
  detect::ManifestDetection d = s.detections;
  ASSERT_EQ(d.captures.size(), 1u);
  const Calibration cal = Calibrate(d);
  EXPECT_EQ(cal.levels.size(), 1u);
  EXPECT_EQ(cal.forward[0].degrees[2], 0);
  ASSERT_NE(cal.Forward("intensity"), nullptr);  // the vignetting map at that level
  const Errors e = Measure(ModelOf(cal), *s.truth, {1.0});
  EXPECT_LE(e.forward_rms, 0.05);
}

// Issue 5's real-data target: EuRoC.png, one level, geometric leave-one-tag-out RMS ≤ 0.12 px.
TEST(RealImages, EuRoCCalibratesToTheTarget) {
  const char* root = std::getenv("ORTHOCAL_REALDATA");
  if (!root) GTEST_SKIP() << "ORTHOCAL_REALDATA is not set; skipping EuRoC.png";
  const fs::path image = fs::path(root) / "aprilgrid-rs" / "EuRoC.png";
  if (!fs::exists(image)) GTEST_SKIP() << image << " is missing";
  const fs::path manifest =
      fs::temp_directory_path() / ("orthocal_euroc_" + std::to_string(::getpid()) + ".json");
  {
    std::FILE* f = std::fopen(manifest.c_str(), "w");
    std::fprintf(
        f,
        R"({"target": {"type": "aprilgrid", "rows": 6, "cols": 6, "tag_size": 0.088, "tag_spacing": 0.3,
                  "border_bits": 2, "corner_squares": true}, "captures": [{"image": "%s"}]})",
        image.c_str());
    std::fclose(f);
  }
  const detect::ManifestDetection d =
      detect::DetectManifest(detect::LoadManifest(manifest.string()));
  fs::remove(manifest);
  const Calibration cal = Calibrate(d);
  const double lx = cal.forward[0].loo_rms, ly = cal.forward[1].loo_rms;
  const double geometric = std::sqrt(lx * lx + ly * ly);
  std::printf("EuRoC.png: %d corners; LOO RMS pixel_x %.4f, pixel_y %.4f, as a distance %.4f px\n",
              cal.corner_points, lx, ly, geometric);
  EXPECT_EQ(cal.corner_points, 144);
  EXPECT_LE(geometric, 0.12);
}

}  // namespace
}  // namespace orthocal::plane
