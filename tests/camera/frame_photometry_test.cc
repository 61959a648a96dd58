// The photometry over the frame on the set: testdata's photometry_20 scene (20 views,
// gamma 2.2, vignetting -40 % at the corners, 5 levels with flats), rendered, detected and
// calibrated as a user's images are; the level recovered from the true intensity at random
// pixels of the covered frame and random levels across the range.
#include "orthocal/camera/frame_photometry.h"

#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <string>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "orthocal/camera/camera_calibration.h"
#include "orthocal/core/error.h"
#include "orthocal/detect/capture_manifest.h"
#include "orthocal/detect/manifest_detection.h"
#include "orthocal/report/camera_report.h"
#include "orthocal/sim/scene.h"
#include "orthocal/sim/simulate.h"
#include "orthocal/verdict/quality_verdict.h"
#include "support/photometry_truth.h"

namespace orthocal::camera {
namespace {

namespace fs = std::filesystem;

struct Set {
  sim::Scene scene;
  detect::CaptureManifest manifest;
  CameraCalibration calibration;
};

const Set& Rendered() {
  static const Set s = [] {
    Set out;
    out.scene =
        sim::LoadScene(std::string(ORTHOCAL_SOURCE_DIR) + "/testdata/scenes/photometry_20.json");
    out.scene.supersample =
        1;  // the flats are uniform inside the board; the test's time goes to rendering
    const fs::path dir =
        fs::path(::testing::TempDir()) / ("frame_photometry_" + std::to_string(getpid()));
    fs::remove_all(dir);
    sim::Simulate(out.scene, dir.string());
    out.manifest = detect::LoadManifest((dir / "manifest.json").string());
    out.calibration = CalibrateCamera(detect::DetectManifest(out.manifest));
    return out;
  }();
  return s;
}

TEST(FramePhotometry, RecoversTheLevelOverTheFrameAtLevelsBetweenTheCapturedOnes) {
  const Set& s = Rendered();
  std::string why;
  model::CameraModel m = s.calibration.model;
  m.photometry = FitFramePhotometry(s.manifest, m, {}, &why);
  ASSERT_TRUE(m.photometry) << why;
  const PhotometryTruthError e = PhotometryErrorAgainstTruth(m, s.scene, 20000, 11);
  std::printf(
      "%d flats, %d samples, degree %d in the pixel and %d in intensity: %.3f %% RMS, p99 %.3f %%, "
      "max %.3f %% "
      "over %.1f %% of the frame\n",
      m.photometry->flats, m.photometry->samples, m.photometry->level.degrees[0],
      m.photometry->level.degrees[2], 100 * e.rms, 100 * e.p99, 100 * e.max,
      100 * m.summary.coverage);
  // Issue 26's target, 0.2 %; 0.040 % measured (0.19 % with the 5 × 5 medians before it).
  EXPECT_LT(e.rms, 0.002);
  EXPECT_LT(e.p99, 0.006);
  // The printed level error is under the truth's here (0.56 of it measured: the regression of
  // the level on a noisy intensity is biased in a way no held-out sample shows), and within a
  // factor of 2 of it.
  EXPECT_GT(m.photometry->level_error / e.rms, 0.5);
  EXPECT_LT(m.photometry->level_error / e.rms, 2.0);
  // Each of the three inner levels held out from a model of the other four: across twice the
  // gap, above the error between the captured levels (0.10 % measured) and still small.
  ASSERT_TRUE(m.photometry->level_cv_by_level);
  EXPECT_GT(*m.photometry->level_cv_by_level, e.rms);
  EXPECT_LT(*m.photometry->level_cv_by_level, 0.005);
  EXPECT_GT(m.summary.coverage, 0.75);
  EXPECT_EQ(m.photometry->level_min, 0.2);
  EXPECT_EQ(m.photometry->level_max, 1.0);
  // The camera report draws the photometry and its response curves (read back as images).
  CameraCalibration with_photometry = s.calibration;
  with_photometry.model = m;
  const fs::path report =
      fs::path(::testing::TempDir()) / ("frame_photometry_report_" + std::to_string(getpid()));
  const std::string index =
      report::WriteCameraReport(report.string(), with_photometry, verdict::CameraVerdict(m));
  for (const char* figure : {"photometry.png", "response.png"}) {
    EXPECT_FALSE(cv::imread((report / figure).string()).empty()) << figure;
  }
  std::ifstream html(index);
  const std::string text((std::istreambuf_iterator<char>(html)), std::istreambuf_iterator<char>());
  EXPECT_NE(text.find("<img src=\"response.png\""), std::string::npos);
  fs::remove_all(report);
  // Intensity() inverts Level() exactly.
  for (const Eigen::Vector2d& p : {Eigen::Vector2d(320, 240), Eigen::Vector2d(100, 400)}) {
    for (double level : {0.25, 0.55, 0.95}) {
      const auto intensity = m.Intensity(p, level);
      ASSERT_TRUE(intensity);
      EXPECT_NEAR(m.Level(p, *intensity), level, 1e-10);
    }
  }
}

// A scene of testdata/scenes rendered, detected and calibrated as a user's images are, with its
// photometry over the frame; `adjust` changes the scene first.
struct Photometric {
  sim::Scene scene;
  CameraCalibration calibration;
  PhotometryTruthError truth;
};
Photometric CalibratedScene(const std::string& name,
                            const std::function<void(sim::Scene*)>& adjust = {}) {
  Photometric out;
  out.scene = sim::LoadScene(std::string(ORTHOCAL_SOURCE_DIR) + "/testdata/scenes/" + name);
  if (adjust) adjust(&out.scene);
  const fs::path dir = fs::path(::testing::TempDir()) / ("photometric_" + std::to_string(getpid()) +
                                                         "_" + fs::path(name).stem().string());
  fs::remove_all(dir);
  sim::Simulate(out.scene, dir.string());
  const detect::CaptureManifest manifest = detect::LoadManifest((dir / "manifest.json").string());
  const detect::ManifestDetection detections = detect::DetectManifest(manifest);
  out.calibration = CalibrateCamera(detections);
  AddFramePhotometry(manifest, detections, &out.calibration);
  fs::remove_all(dir);
  if (out.calibration.model.photometry)
    out.truth = PhotometryErrorAgainstTruth(out.calibration.model, out.scene, 20000, 11);
  return out;
}

std::string LevelsStatus(const model::CameraModel& m) {
  for (const verdict::QualityCheck& c : verdict::CameraVerdict(m).checks) {
    if (c.name == "levels") return c.status;
  }
  return "";
}

void Print(const Photometric& r) {
  const model::FramePhotometry& p = *r.calibration.model.photometry;
  std::printf(
      "%d samples (%d of white gaps), %s, degree %d in the pixel: %.3f %% RMS, p99 %.3f %% "
      "against the truth; printed level error %.3f %% (%.2f of the truth's; scatter %.3f %%)\n",
      p.samples, p.white_samples, p.structure.c_str(), p.level.degrees[0], 100 * r.truth.rms,
      100 * r.truth.p99, 100 * p.level_error, p.level_error / r.truth.rms, 100 * p.level_noise_rms);
}

// Issue 26's set: 30 views of a wide lens at levels 0.5 and 1 only, gamma 2.2, vignetting to
// 40 % at the corners, 8-bit, no flats: the white gaps alone carry the brightness. A joint
// polynomial cannot follow the response between two levels (13 % against the truth before);
// the separable structure, a response in log intensity times a vignetting, can.
TEST(FramePhotometry, TwoLevelsWithoutFlatsAreWithinAboutOnePercentOfTheTruth) {
  const Photometric r = CalibratedScene("photometry_two_levels_30.json");
  ASSERT_TRUE(r.calibration.model.photometry) << r.calibration.photometry_note;
  Print(r);
  const model::FramePhotometry& p = *r.calibration.model.photometry;
  EXPECT_EQ(p.flats, 0);
  EXPECT_EQ(p.structure, "separable");
  // The targets, 1 % and 3 %; 0.22 % and 0.64 % measured (docs/calibration.md).
  EXPECT_LT(r.truth.rms, 0.01);
  EXPECT_LT(r.truth.p99, 0.03);
  // What calibrate prints is the model's error against the truth (0.74 of it measured; the
  // issue asks for 30 %), where the held-out RMS of the samples is ten times it.
  EXPECT_GT(p.level_error / r.truth.rms, 0.6);
  EXPECT_LT(p.level_error / r.truth.rms, 1.4);
  EXPECT_FALSE(p.response_assumed);   // vignetting spreads the two levels until they meet
  EXPECT_FALSE(p.level_cv_by_level);  // no inner level to hold out
  EXPECT_EQ(LevelsStatus(r.calibration.model), "pass");
}

// Two levels far apart (0.3 and 1) with little vignetting and a response that is no gamma curve
// (f(E) = 1.8 E − 0.8 E²): nothing measures the response between the levels, and the fit's
// curve there is several per cent off. The verdict must not pass it, and says what to capture.
TEST(FramePhotometry, TwoLevelsFarApartAreNotPassed) {
  const Photometric r = CalibratedScene("photometry_two_levels_apart.json");
  ASSERT_TRUE(r.calibration.model.photometry) << r.calibration.photometry_note;
  Print(r);
  EXPECT_GT(r.truth.rms, 0.03);  // the case the check is for: 3.3 % measured
  EXPECT_TRUE(r.calibration.model.photometry->response_assumed);
  EXPECT_NE(LevelsStatus(r.calibration.model), "pass");
}

// Three levels of a linear response (gamma 1) on a 16-bit camera, white gaps only: the path
// where the response is easy stays exact (issue 26: 0.034 % before it, 0.023 % at 1920 × 1080).
// Rendered at half the scene's size, for the test's time.
TEST(FramePhotometry, ThreeLinearLevelsOnSixteenBitsStayExact) {
  const Photometric r = CalibratedScene("photometry_linear_three.json", [](sim::Scene* s) {
    s->camera.width /= 2, s->camera.height /= 2;
    s->camera.fx /= 2, s->camera.fy /= 2, s->camera.cx /= 2, s->camera.cy /= 2;
    s->supersample = 1;
  });
  ASSERT_TRUE(r.calibration.model.photometry) << r.calibration.photometry_note;
  Print(r);
  EXPECT_LT(r.truth.rms, 0.001);
  EXPECT_EQ(LevelsStatus(r.calibration.model), "pass");
}

TEST(FramePhotometry, WithoutFlatsAtTwoLevelsThereIsNoneAndItSaysWhy) {
  // Two views and flats of one level (never read: the levels are checked first).
  model::CameraModel m;
  m.width = 640, m.height = 480;
  for (const char* id : {"0", "1"}) {
    model::CameraView v;
    v.id = id;
    v.hull = {{100, 100}, {300, 100}, {300, 300}, {100, 300}};
    m.views.push_back(v);
  }
  detect::CaptureManifest one;
  for (const char* id : {"0", "1"})
    one.flats.push_back({"flat.png", "/nonexistent/flat.png", 1.0, id, ""});
  std::string why;
  EXPECT_FALSE(FitFramePhotometry(one, m, {}, &why));
  EXPECT_NE(why.find("one level"), std::string::npos) << why;
  detect::CaptureManifest untied = one;
  for (detect::ManifestImage& f : untied.flats) f.pose = "";
  EXPECT_FALSE(FitFramePhotometry(untied, m, {}, &why));
  EXPECT_NE(why.find("no flats tied to the views"), std::string::npos) << why;
  // At two levels the flats are read, and a missing one is an error naming it.
  detect::CaptureManifest two = one;
  two.flats.push_back({"flat2.png", "/nonexistent/flat2.png", 0.5, "0", ""});
  EXPECT_THROW(FitFramePhotometry(two, m), InputError);
}

}  // namespace
}  // namespace orthocal::camera
