// measure_camera_truth CALIB.json SCENE.json: a camera model's projection error against the scene's
// truth over the covered frame (tests/support/camera_truth.h), for the figures of
// docs/calibration.md; and its photometry, when it has one (tests/support/photometry_truth.h).
// A plane calibration (one pose) is measured over its board (tests/support/plane_truth.h): the
// forward map, the inverse round trip and the level, at the scene's levels and between them.
#include <cstdio>

#include "orthocal/core/error.h"
#include "orthocal/model/calibration_file.h"
#include "orthocal/sim/scene.h"
#include "support/camera_truth.h"
#include "support/photometry_truth.h"
#include "support/plane_truth.h"

int main(int argc, char** argv) {
  if (argc != 3) {
    std::fprintf(stderr, "usage: measure_camera_truth CALIB.json SCENE.json\n");
    return 2;
  }
  try {
    const orthocal::model::CalibrationFile file = orthocal::model::LoadCalibration(argv[1]);
    const orthocal::sim::Scene scene = orthocal::sim::LoadScene(argv[2]);
    if (file.kind() == orthocal::model::ModelKind::kPlane) {
      const orthocal::sim::CameraTruth truth(scene);
      std::vector<double> between;
      for (size_t i = 0; i + 1 < scene.levels.size(); ++i)
        between.push_back(0.5 * (scene.levels[i] + scene.levels[i + 1]));
      const orthocal::plane::Errors at =
          orthocal::plane::Measure(file.plane(), truth, scene.levels);
      const orthocal::plane::Errors mid = orthocal::plane::Measure(file.plane(), truth, between);
      std::printf(
          "plane model against the truth over the board: forward %.4f px RMS, inverse round trip "
          "%.4f px RMS; level from the true intensity %.3f %% RMS (max %.3f %%) at the scene's "
          "levels, %.3f %% RMS (max %.3f %%) between them\n",
          at.forward_rms, at.round_trip_rms, 100 * at.brightness_rms, 100 * at.brightness_max,
          100 * mid.brightness_rms, 100 * mid.brightness_max);
      return 0;
    }
    const orthocal::model::CameraModel& m = file.camera();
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
      const orthocal::PhotometryTruthError at =
          orthocal::PhotometryErrorAgainstTruth(m, scene, 20000, 5, scene.levels);
      std::printf("photometry at the scene's levels only: %.3f %% RMS, p99 %.3f %%\n", 100 * at.rms,
                  100 * at.p99);
    }
  } catch (const orthocal::InputError& e) {
    std::fprintf(stderr, "measure_camera_truth: %s\n", e.what());
    return 2;
  }
  return 0;
}
