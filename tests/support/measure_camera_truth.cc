// measure_camera_truth CALIB.json SCENE.json: a camera model's projection error against the scene's
// truth over the covered frame (tests/support/camera_truth.h), for the figures of
// docs/calibration.md; and its photometry, when it has one (tests/support/photometry_truth.h).
#include <cstdio>

#include "orthocal/core/error.h"
#include "orthocal/model/calibration_file.h"
#include "orthocal/sim/scene.h"
#include "support/camera_truth.h"
#include "support/photometry_truth.h"

int main(int argc, char** argv) {
  if (argc != 3) {
    std::fprintf(stderr, "usage: measure_camera_truth CALIB.json SCENE.json\n");
    return 2;
  }
  try {
    const orthocal::model::CameraModel m = orthocal::model::LoadCameraCalibration(argv[1]);
    const orthocal::sim::Scene scene = orthocal::sim::LoadScene(argv[2]);
    const orthocal::TruthError e =
        orthocal::ProjectionErrorAgainstTruth(m, scene.camera, m.DefaultLevel());
    std::printf(
        "covered %.1f %% of the frame (%d grid pixels 8 px apart); projection error against the "
        "truth: %.4f px RMS, "
        "%.4f px max (after the frames' best rotation, %.4f deg; %.4f px RMS before it)\n",
        100 * m.summary.coverage, e.points, e.rms, e.max, e.rotation_deg, e.same_frame_rms);
    if (m.photometry) {
      const orthocal::PhotometryTruthError p = orthocal::PhotometryErrorAgainstTruth(m, scene);
      std::printf(
          "photometry: the level from the true intensity at %d random covered pixels and levels in "
          "[%g, %g]: "
          "%.3f %% RMS, p99 %.3f %%, max %.3f %%\n",
          p.points, m.photometry->level_min, m.photometry->level_max, 100 * p.rms, 100 * p.p99,
          100 * p.max);
    }
  } catch (const orthocal::InputError& e) {
    std::fprintf(stderr, "measure_camera_truth: %s\n", e.what());
    return 2;
  }
  return 0;
}
