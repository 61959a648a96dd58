// The quality verdict on sets whose faults are known by construction: a board filling 30 % of the
// frame, two captures of different brightness entered at one level, views of one tilt only, and
// sets without those faults.
#include "orthocal/verdict/quality_verdict.h"

#include <cstdio>
#include <string>

#include <gtest/gtest.h>

#include "orthocal/camera/camera_calibration.h"
#include "orthocal/core/error.h"
#include "orthocal/sim/scene.h"
#include "support/brown_scene.h"
#include "support/truth_detections.h"

namespace orthocal::verdict {
namespace {

using plane::Calibrate;
using plane::CalibrationOptions;

const QualityCheck& Check(const Verdict& v, const std::string& name) {
  for (const QualityCheck& c : v.checks) {
    if (c.name == name) return c;
  }
  static const QualityCheck none{"missing", "missing", 0, "", "", ""};
  return none;
}

// One pose of a fisheye camera at `distance` (m): 0.40 m puts the 6 × 6 board over about 30 % of
// the frame.
sim::Scene OnePose(double distance) {
  return sim::ParseScene(R"({"type": "camera",
    "target": {"type": "aprilgrid", "family": "tag36h11", "rows": 6, "cols": 6,
               "tag_size": 0.088, "tag_spacing": 0.3, "border_bits": 2, "corner_squares": true},
    "camera": {"width": 800, "height": 640, "fx": 300.0, "fy": 300.5, "cx": 401.3, "cy": 318.2,
               "model": "kannala_brandt", "k1": 0.02, "k2": -0.01, "k3": 0.004, "k4": -0.001},
    "pose": {"distance": )" + std::to_string(distance) +
                             R"(, "rotation_deg": [8.0, -10.0, 2.0], "offset": [0.0, 0.0]},
    "levels": [0.3, 0.6, 1.0]})",
                         "one_pose", ".");
}

sim::Scene Views(double max_tilt_deg, int seed) {
  return sim::ParseScene(BrownSceneJson(12, seed, max_tilt_deg), "views", ".");
}

TEST(QualityVerdict, ABoardOverAThirdOfTheFrameIsFlaggedAndAFullOneIsNot) {
  const detect::ManifestDetection far = TruthDetections(OnePose(0.40), 0.05, 3);
  const Verdict v = PlaneVerdict(Calibrate(far), far);
  const QualityCheck& c = Check(v, "coverage");
  EXPECT_GT(c.value, 0.25);
  EXPECT_LT(c.value, 0.35);
  EXPECT_EQ(c.status, "warn") << c.detail;
  EXPECT_NE(v.status, "pass");
  EXPECT_EQ(Check(v, "tilt").status, "n/a");
  const detect::ManifestDetection near = TruthDetections(OnePose(0.25), 0.05, 3);
  const Verdict near_verdict = PlaneVerdict(Calibrate(near), near);
  const QualityCheck& full = Check(near_verdict, "coverage");
  EXPECT_GT(full.value, 0.5);
  EXPECT_EQ(full.status, "pass") << full.detail;
  std::printf("coverage: %.3f at 0.40 m (%s), %.3f at 0.25 m (%s)\n", c.value, c.status.c_str(),
              full.value, full.status.c_str());
}

// The issue's case: two captures of different true brightness entered with no level (both at
// level 1). Screening refuses the set; with the screening off, the verdict fails it on its own.
TEST(QualityVerdict, TwoBrightnessesEnteredAtOneLevelFailTheLevelsCheck) {
  detect::ManifestDetection d = TruthDetections(OnePose(0.25), 0.05, 4);
  detect::ManifestDetection one_level;
  one_level.manifest = d.manifest;
  one_level.target = d.target;
  for (detect::CaptureDetection c : d.captures) {
    if (c.level < 0.5) continue;  // the 0.6 and 1.0 captures, both entered at level 1
    c.white_level = c.level == 1.0 ? 233.0 : 171.0;
    c.level = 1.0;
    one_level.captures.push_back(c);
  }
  ASSERT_EQ(one_level.captures.size(), 2u);
  EXPECT_THROW(Calibrate(one_level), InputError);
  CalibrationOptions unscreened;
  unscreened.screen_captures = false;
  const Verdict v = PlaneVerdict(Calibrate(one_level, unscreened), one_level);
  const QualityCheck& c = Check(v, "levels");
  EXPECT_EQ(c.status, "fail") << c.detail;
  EXPECT_NEAR(c.value, (233.0 - 171.0) / 233.0, 1e-12);
  EXPECT_EQ(v.status, "fail");
  // Repeats that agree (and levels in order) pass.
  for (detect::CaptureDetection& capture : d.captures) capture.white_level = 240.0 * capture.level;
  EXPECT_EQ(Check(PlaneVerdict(Calibrate(d), d), "levels").status, "pass");
}

camera::CameraCalibrationOptions Pinhole() {
  camera::CameraCalibrationOptions o;
  o.core = model::CoreProjection::kPinhole;
  o.degree = 3;
  o.radial_degree = 5;
  o.level_degree = 0;
  return o;
}

TEST(QualityVerdict, ViewsOfOneTiltAreFlaggedAndTiltedOnesPass) {
  const model::CameraModel flat =
      camera::CalibrateCamera(TruthDetections(Views(2.0, 11), 0.05, 5), Pinhole()).model;
  const Verdict one = CameraVerdict(flat);
  const QualityCheck& t = Check(one, "tilt");
  EXPECT_LT(t.value, 10.0);
  EXPECT_EQ(t.status, "fail") << t.detail;
  EXPECT_EQ(one.status, "fail");
  std::printf("tilt: %.2f deg with tilts up to 2 deg (%s)\n", t.value, t.status.c_str());
  const model::CameraModel tilted =
      camera::CalibrateCamera(TruthDetections(Views(45.0, 12), 0.05, 6), Pinhole()).model;
  const Verdict good = CameraVerdict(tilted);
  EXPECT_EQ(Check(good, "tilt").status, "pass") << Check(good, "tilt").detail;
  EXPECT_EQ(Check(good, "views").status, "pass");
  EXPECT_EQ(Check(good, "held_out").status, "pass") << Check(good, "held_out").detail;
  EXPECT_EQ(Check(good, "outliers").status, "pass");
  std::printf("tilt: %.2f deg with tilts up to 45 deg (%s)\n", Check(good, "tilt").value,
              Check(good, "tilt").status.c_str());
}

}  // namespace
}  // namespace orthocal::verdict
