#include "orthocal/report/rig_report.h"

#include <cmath>
#include <filesystem>
#include <sstream>

#include "html.h"
#include "orthocal/io/atomic_file.h"
#include "orthocal/report/camera_report.h"

namespace orthocal::report {

namespace fs = std::filesystem;

std::string WriteRigReport(const std::string& dir, const camera::RigCalibration& calibration,
                           const model::RigModel& rig, const verdict::Verdict& verdict,
                           const std::vector<verdict::Verdict>& camera_verdicts,
                           const RigEpipolar& epipolar) {
  fs::create_directories(dir);
  for (size_t c = 0; c < rig.cameras.size(); ++c) {
    WriteCameraReport((fs::path(dir) / rig.cameras[c].id).string(),
                      calibration.cameras[c].calibration, camera_verdicts[c]);
  }
  const model::RigModel::Camera& ref = rig.cameras[static_cast<size_t>(rig.reference)];
  const std::string units = ref.model.board_units.empty() ? "board units" : ref.model.board_units;
  std::ostringstream h;
  h << "<!doctype html>\n<html><head><meta charset=\"utf-8\"><title>orthocal rig calibration "
       "report</title>\n"
    << kStyle << "</head><body>\n<h1>orthocal rig calibration report</h1>\n<p><code>"
    << Html(rig.manifest) << "</code>: " << rig.cameras.size() << " cameras, " << rig.moments.size()
    << " moments; the reference camera is <b>" << Html(ref.id)
    << "</b>. Every lens, the extrinsics and one board pose per moment were refined at once: RMS "
    << Fixed(rig.rms, 4) << " px, &sigma;&#770; " << Fixed(rig.sigma, 4) << " px, "
    << rig.iterations << " iterations.</p>\n"
    << ProvenanceHtml(dir, rig.manifest);
  WriteVerdictTable(h, verdict);
  h << "<h2>Cameras</h2>\n<table><tr><th>camera</th><th>lens</th><th>corners</th><th>RMS in the "
       "rig, px</th><th>alone, px</th><th>held-out views, px</th><th>covered</th><th>its "
       "report</th></tr>\n";
  for (size_t c = 0; c < rig.cameras.size(); ++c) {
    const model::RigModel::Camera& cam = rig.cameras[c];
    const camera::CameraCalibration& cal = calibration.cameras[c].calibration;
    h << "<tr><td>" << Html(cam.id) << "</td><td>" << model::CoreName(cam.model.core)
      << " core, degree " << cal.degree
      << (cal.radial > cal.degree ? " + radial to " + std::to_string(cal.radial) : "")
      << "</td><td>" << cam.corners << "</td><td>" << Fixed(cam.rms, 4) << "</td><td>"
      << Fixed(cam.alone_rms, 4) << "</td><td>" << Fixed(cam.model.summary.view_cv_rms, 4)
      << "</td><td>" << Fixed(100 * cam.model.summary.coverage, 1) << " %</td><td><a href=\""
      << Html(cam.id) << "/index.html\">" << Html(cam.id) << "/index.html</a></td></tr>\n";
  }
  h << "</table>\n<p>Where each camera's views put corners (its report says more):</p>\n<p>";
  for (const model::RigModel::Camera& cam : rig.cameras) {
    h << "<img src=\"" << Html(cam.id) << "/coverage.png\" alt=\"coverage of " << Html(cam.id)
      << "\" style=\"width:" << (96 / std::max<size_t>(rig.cameras.size(), 1)) << "%\">";
  }
  h << "</p>\n<h2>Extrinsics</h2>\n<p>Each camera's frame from " << Html(ref.id)
    << "'s: p<sub>camera</sub> = R p<sub>" << Html(ref.id)
    << "</sub> + t. &plusmn; is one standard deviation, from the covariance over every parameter "
       "(the lenses and the board poses included).</p>\n<table><tr><th>camera</th><th>baseline, "
    << units << "</th><th>rotation, deg</th><th>t, " << units
    << "</th><th>rotation vector, deg</th><th>shared moments</th></tr>\n";
  for (const model::RigModel::Camera& cam : rig.cameras) {
    if (&cam == &ref) continue;
    const Eigen::Vector3d& t = cam.camera_from_reference.translation;
    const Eigen::Vector3d r = cam.camera_from_reference.rotation * 180 / M_PI;
    const Eigen::Vector3d st =
        cam.covariance.bottomRightCorner<3, 3>().diagonal().cwiseMax(0.0).cwiseSqrt();
    const Eigen::Vector3d sr =
        cam.covariance.topLeftCorner<3, 3>().diagonal().cwiseMax(0.0).cwiseSqrt() * 180 / M_PI;
    auto triple = [](const Eigen::Vector3d& v, const Eigen::Vector3d& s, int digits) {
      std::string out;
      for (int i = 0; i < 3; ++i)
        out += (i ? ", " : "") + Fixed(v[i], digits) + " &plusmn; " + Fixed(s[i], digits);
      return out;
    };
    const double baseline = t.norm();
    const double baseline_sd =
        baseline > 0
            ? std::sqrt(std::max(
                  0.0, (t / baseline).dot(cam.covariance.bottomRightCorner<3, 3>() * t / baseline)))
            : 0.0;
    h << "<tr><td>" << Html(cam.id) << "</td><td>" << Fixed(baseline, 6) << " &plusmn; "
      << Fixed(baseline_sd, 6) << "</td><td>" << Fixed(r.norm(), 4) << "</td><td>"
      << triple(t, st, 6) << "</td><td>" << triple(r, sr, 4) << "</td><td>" << cam.moments_shared
      << "</td></tr>\n";
  }
  h << "</table>\n<h2>The rectified pair</h2>\n";
  if (!epipolar.pair_checked) {
    h << "<p>No pair was checked.</p>\n";
  } else {
    const correct::EpipolarCheck& e = epipolar.check;
    h << "<p>" << Html(epipolar.left) << " and " << Html(epipolar.right)
      << " rectified with orthocal's own models (<code>orthocal undistort --rectify</code>): the "
         "vertical disparity of every corner both cameras saw at a moment, rectified from its "
         "observed pixel in each, over "
      << e.points << " corners: <b>" << Fixed(e.rms, 4) << " px RMS</b>, median "
      << Fixed(e.median, 4) << " px, max " << Fixed(e.max, 4) << " px, mean " << Fixed(e.mean, 4)
      << " px. The two corners' detection noise is in it (about &radic;2 times the residual "
         "per component for equal cameras); a rectification error would show as a mean or a "
         "large RMS beside the residuals.";
    if (e.uncovered > 0)
      h << " " << e.uncovered << " more lie outside a camera's covered frame and are left out.";
    h << "</p>\n";
  }
  return FinishPage(&h, dir, rig.notes);
}

}  // namespace orthocal::report
