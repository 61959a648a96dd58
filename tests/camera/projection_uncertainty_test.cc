// The predicted projection uncertainty against the error from the truth and its spread over 50
// noise seeds, on three lenses: a long lens with three levels per view, the wide Brown–Conrady
// scene of the docs (30 views) and the Kannala–Brandt fisheye (30 views). Both sides are the
// error after the best rotation between the calibrated and the true camera frames (the gauge
// fixes the frame; the truth is the same camera up to that rotation). The closed form of
// camera_calibration.h is first order, so with the noise small the two must agree.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include <Eigen/Dense>
#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include "orthocal/camera/camera_calibration.h"
#include "orthocal/sim/scene.h"
#include "support/camera_truth.h"
#include "support/truth_detections.h"

namespace orthocal::camera {
namespace {

constexpr double kSigma = 0.03;  // px per component, as the docs' figures
constexpr int kSeeds = 50;

sim::Scene Testdata(const std::string& name) {
  return sim::LoadScene(std::string(ORTHOCAL_SOURCE_DIR) + "/testdata/scenes/" + name);
}

sim::Scene WideScene() { return Testdata("wide_brown_30.json"); }

sim::Scene LongLensScene() {
  return sim::ParseScene(R"({"type": "camera",
    "target": {"type": "aprilgrid", "family": "tag36h11", "rows": 6, "cols": 6, "tag_size": 0.04,
               "tag_spacing": 0.3, "border_bits": 2, "corner_squares": true},
    "camera": {"width": 1920, "height": 1080, "fx": 3100, "fy": 3101, "cx": 968.4, "cy": 533.9,
               "model": "brown_conrady", "k1": -0.09, "k2": 0.2},
    "pose_generator": {"count": 25, "distance": [0.9, 1.5], "max_tilt_deg": 40, "max_roll_deg": 15,
                       "margin_px": 6, "in_view": 0.9, "seed": 5},
    "levels": [0.25, 0.5, 1.0]})",
                         "long", ".");
}

// A lens shape each seed fits alike, with room for the truth.
CameraCalibrationOptions Fixed(model::CoreProjection core, int degree, int radial, int level) {
  CameraCalibrationOptions o;
  o.core = core;
  o.degree = degree;
  o.radial_degree = radial;
  o.level_degree = level;
  o.outlier_sigma = 0;
  return o;
}

// The frame's centre and, towards each of its corners, the covered pixel nearest to it.
std::vector<Eigen::Vector2d> Probes(const model::CameraModel& m) {
  const Eigen::Vector2d centre(0.5 * (m.width - 1), 0.5 * (m.height - 1));
  std::vector<Eigen::Vector2d> out = {centre};
  for (const Eigen::Vector2d& corner :
       {Eigen::Vector2d(0, 0), Eigen::Vector2d(m.width - 1, 0), Eigen::Vector2d(0, m.height - 1),
        Eigen::Vector2d(m.width - 1, m.height - 1)}) {
    for (double t = 0.02; t < 1; t += 0.01) {
      const Eigen::Vector2d p = corner + t * (centre - corner);
      if (m.Covered(p)) {
        out.push_back(p);
        break;
      }
    }
  }
  return out;
}

struct Agreement {
  double predicted = 0, actual = 0, spread = 0;  // px per component
};

// Over kSeeds noise seeds: at each probe, the predicted σ (RMS over seeds), the actual error
// against the truth after the frames' best rotation (RMS), and its spread (the seeds' standard
// deviation, the mean taken out).
std::vector<Agreement> Measure(const sim::Scene& scene, const CameraCalibrationOptions& options) {
  std::vector<Eigen::Vector2d> probes;
  std::vector<Eigen::Vector3d> rays;
  std::vector<std::vector<Eigen::Vector2d>> errors;
  std::vector<Agreement> out;
  for (int seed = 1; seed <= kSeeds; ++seed) {
    const CameraCalibration c =
        CalibrateCamera(TruthDetections(scene, kSigma, 1000 + seed), options);
    EXPECT_TRUE(c.uncertainty);
    if (!c.uncertainty) return {};
    const double level = c.model.DefaultLevel();
    if (probes.empty()) {
      probes = Probes(c.model);
      for (const Eigen::Vector2d& p : probes)
        rays.push_back(scene.camera.Unproject(p)->normalized());
      errors.resize(probes.size());
      out.resize(probes.size());
    }
    const TruthError e = ProjectionErrorAgainstTruth(c.model, scene.camera, level);
    const Eigen::Matrix3d q =
        e.rotation.norm() > 0
            ? Eigen::AngleAxisd(e.rotation.norm(), e.rotation.normalized()).toRotationMatrix()
            : Eigen::Matrix3d::Identity();
    for (size_t i = 0; i < probes.size(); ++i) {
      const auto p = c.model.Project(q * rays[i], level);
      const auto sigma = c.uncertainty->SigmaAt(c.model, probes[i], level);
      EXPECT_TRUE(p && sigma);
      if (!p || !sigma) return {};
      errors[i].push_back(*p - probes[i]);
      out[i].predicted += *sigma * *sigma / kSeeds;
    }
  }
  for (size_t i = 0; i < probes.size(); ++i) {
    Eigen::Vector2d mean = Eigen::Vector2d::Zero();
    for (const Eigen::Vector2d& d : errors[i]) mean += d / kSeeds;
    for (const Eigen::Vector2d& d : errors[i]) {
      out[i].actual += d.squaredNorm() / (2.0 * kSeeds);
      out[i].spread += (d - mean).squaredNorm() / (2.0 * (kSeeds - 1));
    }
    out[i].predicted = std::sqrt(out[i].predicted);
    out[i].actual = std::sqrt(out[i].actual);
    out[i].spread = std::sqrt(out[i].spread);
    std::printf(
        "  pixel (%6.1f, %6.1f): predicted %.4f px, actual %.4f px against the truth, spread over "
        "%d seeds %.4f px; predicted/actual %.2f, predicted/spread %.2f\n",
        probes[i].x(), probes[i].y(), out[i].predicted, out[i].actual, kSeeds, out[i].spread,
        out[i].predicted / out[i].actual, out[i].predicted / out[i].spread);
  }
  return out;
}

void ExpectAgreement(const std::vector<Agreement>& all, const char* lens) {
  ASSERT_EQ(all.size(), 5u) << lens;
  for (size_t i = 0; i < all.size(); ++i) {
    const Agreement& a = all[i];
    EXPECT_GT(a.predicted / a.actual, 0.67) << lens << " probe " << i;
    EXPECT_LT(a.predicted / a.actual, 1.5) << lens << " probe " << i;
    EXPECT_GT(a.predicted / a.spread, 0.75) << lens << " probe " << i;
    EXPECT_LT(a.predicted / a.spread, 1.25) << lens << " probe " << i;
  }
}

TEST(ProjectionUncertainty, MatchesTheErrorAndItsSpreadOverFiftyNoiseSeeds) {
  std::printf("long lens, 25 views at 3 levels:\n");
  ExpectAgreement(Measure(LongLensScene(), Fixed(model::CoreProjection::kPinhole, 3, 5, 1)),
                  "long");
  std::printf("wide Brown-Conrady lens, 30 views:\n");
  ExpectAgreement(Measure(WideScene(), Fixed(model::CoreProjection::kPinhole, 2, 5, 0)), "wide");
  std::printf("Kannala-Brandt fisheye, 30 views:\n");
  ExpectAgreement(
      Measure(Testdata("fisheye_kb_30.json"), Fixed(model::CoreProjection::kEquidistant, 3, 9, 0)),
      "fisheye");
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
  CameraCalibrationOptions options = Fixed(model::CoreProjection::kPinhole, 2, 5, 0);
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
