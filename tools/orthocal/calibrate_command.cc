// orthocal calibrate: detect → lattice → forward and inverse fits → calib.json [+ report].
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>

#include <nlohmann/json.hpp>

#include "calibrate_support.h"
#include "cli_support.h"
#include "orthocal/camera/camera_calibration.h"
#include "orthocal/camera/camera_summary.h"
#include "orthocal/camera/frame_photometry.h"
#include "orthocal/camera/rig_calibration.h"
#include "orthocal/core/error.h"
#include "orthocal/core/fixed_text.h"
#include "orthocal/detect/manifest_detection.h"
#include "orthocal/io/atomic_file.h"
#include "orthocal/model/calibration_file.h"
#include "orthocal/plane/calibration.h"
#include "orthocal/plane/plane_file.h"
#include "orthocal/report/calibration_report.h"
#include "orthocal/report/camera_report.h"
#include "orthocal/verdict/quality_verdict.h"

namespace orthocal::cli {

CalibrateJson VerdictJson(const verdict::Verdict& v) {
  CalibrateJson checks = CalibrateJson::array();
  for (const verdict::QualityCheck& c : v.checks) {
    checks.push_back({{"name", c.name},
                      {"status", c.status},
                      {"value", JsonNumber(c.value)},
                      {"unit", c.unit},
                      {"threshold", c.threshold},
                      {"detail", c.detail}});
  }
  return {{"status", v.status}, {"checks", checks}};
}

void PrintVerdict(const verdict::Verdict& v) {
  int applied = 0;
  for (const verdict::QualityCheck& c : v.checks) applied += c.status != "n/a";
  std::printf("  verdict    %s (the worst of %d checks; docs/calibration.md, \"The verdict\")\n",
              v.status.c_str(), applied);
  for (const verdict::QualityCheck& c : v.checks) {
    if (c.status == "n/a") continue;
    std::printf("    %-4s %-10s %s\n", c.status.c_str(), c.name.c_str(), c.detail.c_str());
  }
}

camera::CameraCalibrationOptions CameraOptionsOf(const CalibrateArgs& a) {
  camera::CameraCalibrationOptions o;
  ParseCameraOptions(a.degrees, a.core, &o);
  if (a.inverse_degrees != "auto")
    throw InputError(
        "--inverse-degrees is for one pose; a camera model chooses its inverse's degree");
  o.initialisation = camera::ParseInitialisation(a.init, "--init");
  o.q = a.q;
  o.outlier_sigma = a.outlier_sigma;
  o.crosscheck = a.crosscheck;
  return o;
}

namespace {

using Json = CalibrateJson;

Json ComponentSummary(const plane::FittedComponent& c) {
  const ComponentDiagnostics& d = c.fit.diagnostics()[0];
  return {{"name", c.name},
          {"unit", c.unit},
          {"degrees", c.degrees},
          {"board_total_degree", c.board_total >= 0 ? Json(c.board_total) : Json(nullptr)},
          {"terms", c.fit.map().exponents().size()},
          {"observations", c.fit.observations()},
          {"rms", JsonNumber(d.rms)},
          {"max", JsonNumber(d.max_abs)},
          {"loo_rms", JsonNumber(c.loo_rms)},
          {"noise_sigma", d.noise_sigma ? JsonNumber(*d.noise_sigma) : Json(nullptr)},
          {"outliers", c.outliers}};
}

// What the printers of a camera calibration need.
struct CameraRun {
  const CalibrateArgs& a;
  const camera::CameraCalibration& c;
  const camera::CameraFigures& f;
  const verdict::Verdict& verdict;
  const std::string& report_index;
  size_t captures = 0;
  double detect_ms = 0, fit_ms = 0;
  bool chosen = true;  // the core and degrees by cross-validation, not as given
};

void PrintCameraJson(const CameraRun& r) {
  const camera::CameraCalibration& c = r.c;
  const model::CameraModel& m = c.model;
  const model::CameraSummary& s = m.summary;
  Json views = Json::array();
  for (const model::CameraView& v : m.views) {
    views.push_back({{"id", v.id},
                     {"corners", v.corners},
                     {"rms", JsonNumber(v.rms)},
                     {"excluded", v.excluded},
                     {"note", v.note}});
  }
  Json trials = Json::array();
  for (const camera::CameraDegreeTrial& t : c.trials) {
    trials.push_back({{"core", model::CoreName(t.core)},
                      {"degree", t.degree},
                      {"radial_degree", t.radial},
                      {"level_degree", t.level_degree},
                      {"terms", t.terms},
                      {"view_cv_rms", JsonNumber(t.cv_rms)}});
  }
  Json outliers = Json::array();
  for (const model::Outlier& x : m.outliers) {
    outliers.push_back({{"component", x.component},
                        {"image", x.image},
                        {"tag_id", x.tag_id},
                        {"corner", x.corner},
                        {"studentised_residual", x.loo_residual}});
  }
  auto optional = [](const std::optional<double>& v) { return v ? JsonNumber(*v) : Json(nullptr); };
  Json j = {
      {"calibration", r.a.output},
      {"model", "camera"},
      {"report", r.report_index.empty() ? Json(nullptr) : Json(r.report_index)},
      {"views", r.f.views_used},
      {"views_excluded", r.f.views_excluded},
      {"observations", s.observations},
      {"initialisation", s.initialisation},
      {"initial_rms", JsonNumber(s.initial_rms)},
      {"core", model::CoreName(m.core)},
      {"degree", c.degree},
      {"radial_degree", c.radial},
      {"level_degree", c.level_degree},
      {"inverse_degree", c.inverse_degree},
      {"iterations", s.iterations},
      {"rms", JsonNumber(s.rms)},
      {"noise_sigma_px", optional(s.noise_sigma)},
      {"view_cv_rms", JsonNumber(s.view_cv_rms)},
      {"coverage", JsonNumber(s.coverage)},
      {"principal_point", {m.principal_point.x(), m.principal_point.y()}},
      {"pinhole_at_axis",
       {{"fx", r.f.fx()}, {"fy", r.f.fy()}, {"cx", r.f.axis.x()}, {"cy", r.f.axis.y()}}},
      {"round_trip",
       {{"polynomial_rms", JsonNumber(s.round_trip_rms)},
        {"polynomial_max", JsonNumber(s.round_trip_max)},
        {"newton_max", JsonNumber(s.newton_max)}}},
      {"crosscheck", s.crosscheck_rms ? Json({{"rms", JsonNumber(*s.crosscheck_rms)},
                                              {"max", JsonNumber(*s.crosscheck_max)}})
                                      : Json(nullptr)},
      {"projection_uncertainty",
       s.uncertainty_center ? Json({{"center", JsonNumber(*s.uncertainty_center)},
                                    {"corners", optional(s.uncertainty_corners)},
                                    {"covered_median", optional(s.uncertainty_covered_median)},
                                    {"covered_max", optional(s.uncertainty_covered_max)},
                                    {"rotation_deg", optional(s.uncertainty_rotation_deg)}})
                            : Json(nullptr)},
      {"photometry",
       m.photometry
           ? Json({{"flats", m.photometry->flats},
                   {"white_samples", m.photometry->white_samples},
                   {"samples", m.photometry->samples},
                   {"pixel_degree", m.photometry->level.degrees[0]},
                   {"intensity_degree", m.photometry->level.degrees[2]},
                   {"level_rms_relative", JsonNumber(m.photometry->level_rms)},
                   {"level_cv_rms_relative", JsonNumber(m.photometry->level_cv_rms)},
                   {"level_noise_rms_relative", JsonNumber(m.photometry->level_noise_rms)},
                   {"level_error_relative", JsonNumber(m.photometry->level_error)},
                   {"level_cv_by_level_relative", m.photometry->level_cv_by_level
                                                      ? JsonNumber(*m.photometry->level_cv_by_level)
                                                      : Json(nullptr)},
                   {"response_assumed", m.photometry->response_assumed},
                   {"structure", m.photometry->structure},
                   {"structure_degrees",
                    {m.photometry->structure_pixel_degree,
                     m.photometry->structure_intensity_degree}}})
           : Json(c.photometry_note)},
      {"per_view", views},
      {"degree_trials", trials},
      {"outliers", outliers},
      {"notes", c.notes},
      {"verdict", VerdictJson(r.verdict)},
      {"timings_ms",
       {{"detect", r.detect_ms}, {"fit", r.fit_ms}, {"crosscheck", c.crosscheck_ms}}}};
  std::printf("%s\n", j.dump(2).c_str());
}

void PrintCameraText(const CameraRun& r) {
  const camera::CameraCalibration& c = r.c;
  const model::CameraModel& m = c.model;
  const model::CameraSummary& s = m.summary;
  std::printf(
      "orthocal calibrate: %d views (%zu captures), %d corner observations of %d corners, %zu "
      "outlier corners\n",
      r.f.views_used, r.captures, s.observations, s.corners, m.outliers.size());
  std::printf("  start      %s, RMS %s px\n", s.initialisation.c_str(),
              Fixed(s.initial_rms, 4).c_str());
  std::printf(
      "  lens       %s core, total degree %d%s%s (%s)\n", model::CoreName(m.core).c_str(), c.degree,
      c.radial > c.degree ? (" + radial terms to degree " + std::to_string(c.radial)).c_str() : "",
      c.level_degree ? (", level degree " + std::to_string(c.level_degree)).c_str() : "",
      r.chosen ? "chosen by cross-validation over views" : "as given");
  std::printf(
      "  fit        RMS %s px after %d alternations; held-out views %s px (cross-validation, split "
      "halves)\n",
      Fixed(s.rms, 4).c_str(), s.iterations, Fixed(s.view_cv_rms, 4).c_str());
  std::printf("  axis       principal point %s, %s (the gauge); pinhole there fx %s, fy %s\n",
              Fixed(r.f.axis.x(), 2).c_str(), Fixed(r.f.axis.y(), 2).c_str(),
              Fixed(r.f.fx(), 2).c_str(), Fixed(r.f.fy(), 2).c_str());
  std::printf(
      "  covered    %.1f %% of the frame; unprojection round trip there: inverse polynomial %s px "
      "RMS (%s max), "
      "with Newton %.1e px max\n",
      100 * s.coverage, Fixed(s.round_trip_rms, 4).c_str(), Fixed(s.round_trip_max, 3).c_str(),
      s.newton_max);
  if (s.uncertainty_center) {
    auto text = [](const std::optional<double>& v) { return v ? Fixed(*v, 4) : std::string("-"); };
    std::printf(
        "  uncertain  predicted projection error (1 sigma): centre %s px, covered frame median %s "
        "/ max %s px, "
        "frame corners up to %s px%s; the camera frame's orientation %s deg\n",
        text(s.uncertainty_center).c_str(), text(s.uncertainty_covered_median).c_str(),
        text(s.uncertainty_covered_max).c_str(), text(s.uncertainty_corners).c_str(),
        s.uncertainty_corners && s.uncertainty_covered_median &&
                *s.uncertainty_corners > 5 * *s.uncertainty_covered_median
            ? " (take views that reach the corners)"
            : "",
        s.uncertainty_rotation_deg ? Fixed(*s.uncertainty_rotation_deg, 5).c_str() : "-");
  }
  if (m.photometry) {
    const model::FramePhotometry& p = *m.photometry;
    std::printf(
        "  photometry level over (pixel, intensity) from %s (%d samples)%s, degree %d in the "
        "pixel and %d in intensity; level error %s %% (against the true levels: what the samples' "
        "scatter of %s %% leaves in the model, and its bias between halves of the views; fit %s "
        "%%, held-out samples %s %%%s)%s\n",
        r.f.photometry_source.c_str(), p.samples,
        p.structure == "separable"
            ? (", a response of degree " + std::to_string(p.structure_intensity_degree) +
               " in log intensity times a vignetting of degree " +
               std::to_string(p.structure_pixel_degree) + " (stored as a joint polynomial)")
                  .c_str()
            : "",
        p.level.degrees[0], p.level.degrees[2], Fixed(100 * p.level_error, 3).c_str(),
        Fixed(100 * p.level_noise_rms, 3).c_str(), Fixed(100 * p.level_rms, 3).c_str(),
        Fixed(100 * p.level_cv_rms, 3).c_str(),
        p.level_cv_by_level
            ? ("; each inner level held out, " + Fixed(100 * *p.level_cv_by_level, 3) + " %")
                  .c_str()
            : "",
        p.response_assumed ? "; at the two levels only: their intensities lie further apart "
                             "than vignetting spreads each, and the response between them is "
                             "assumed"
                           : "");
  } else {
    std::printf("  photometry none: %s\n", c.photometry_note.c_str());
  }
  if (s.crosscheck_rms) {
    std::printf(
        "  crosscheck joint Ceres refinement from the same start: %.2e px RMS, %.2e max from the "
        "alternation over the "
        "covered frame\n",
        *s.crosscheck_rms, *s.crosscheck_max);
  }
  std::printf("  views      worst RMS:");
  for (int i : r.f.worst_views) {
    const model::CameraView& v = m.views[static_cast<size_t>(i)];
    std::printf(" %s %s px%s;", v.id.c_str(), Fixed(v.rms, 3).c_str(),
                v.excluded ? " (excluded)" : "");
  }
  std::printf("\n");
  for (const std::string& n : c.notes) std::printf("  note       %s\n", n.c_str());
  PrintVerdict(r.verdict);
  std::printf(
      "  detection %.0f ms, calibration %.0f ms%s\n", r.detect_ms, r.fit_ms,
      s.crosscheck_rms ? (" (cross-check " + Fixed(c.crosscheck_ms, 0) + " ms)").c_str() : "");
  std::printf("wrote %s\n", io::Shown(r.a.output).c_str());
  if (!r.report_index.empty()) std::printf("wrote the report %s\n", r.report_index.c_str());
}

// Many views: the camera model (calib.json version 2).
int RunCameraCalibration(const CalibrateArgs& a, const detect::ManifestDetection& d,
                         const detect::CaptureManifest& manifest, double detect_ms) {
  const camera::CameraCalibrationOptions o = CameraOptionsOf(a);
  const bool tty = isatty(fileno(stderr));
  const auto t1 = std::chrono::steady_clock::now();
  const auto say = [&](const std::string& m) {  // with the seconds since the fit began
    if (tty)
      std::fprintf(stderr, "orthocal calibrate [%6.2f s]: %s\n", MsSince(t1) / 1000, m.c_str());
  };
  camera::CameraCalibration c = camera::CalibrateCamera(d, o, say);
  camera::AddFramePhotometry(manifest, d, &c, say);  // the photometry over the frame
  const double fit_ms = MsSince(t1);
  io::WriteFileAtomically(a.output, model::ToJson(c.model));
  const verdict::Verdict verdict = verdict::CameraVerdict(c.model);
  std::string report_index;
  if (!a.report.empty()) report_index = report::WriteCameraReport(a.report, c, verdict);
  const camera::CameraFigures figures = camera::FiguresOf(c);
  const CameraRun run{a,
                      c,
                      figures,
                      verdict,
                      report_index,
                      d.captures.size(),
                      detect_ms,
                      fit_ms,
                      a.degrees == "auto" || !o.core};
  if (a.json) {
    PrintCameraJson(run);
  } else {
    PrintCameraText(run);
  }
  return kExitOk;
}

// What the printers of a plane calibration need.
struct PlaneRun {
  const CalibrateArgs& a;
  const plane::Calibration& cal;
  const detect::ManifestDetection& d;
  const verdict::Verdict& verdict;
  const std::string& report_index;
  double detect_ms = 0, fit_ms = 0, total_ms = 0;
};

void PrintPlaneJson(const PlaneRun& r) {
  const plane::Calibration& cal = r.cal;
  const CalibrateArgs& a = r.a;
  Json per_image = Json::array();
  for (const detect::CaptureDetection& c : r.d.captures) {
    per_image.push_back({{"image", c.image},
                         {"level", c.level},
                         {"tags", c.detection.tags_detected},
                         {"corners", c.detection.corners.size()}});
  }
  Json forward = Json::array(), inverse = Json::array(), outliers = Json::array();
  for (const auto& c : cal.forward) forward.push_back(ComponentSummary(c));
  for (const auto& c : cal.inverse) inverse.push_back(ComponentSummary(c));
  for (const auto& o : cal.outliers) {
    outliers.push_back({{"component", o.component},
                        {"image", o.image},
                        {"tag_id", o.tag_id},
                        {"corner", o.corner},
                        {"loo_residual", o.loo_residual}});
  }
  Json excluded = Json::array();
  for (const auto& x : cal.excluded_captures)
    excluded.push_back({{"image", x.image}, {"reason", x.reason}});
  const plane::FittedComponent& px = cal.forward[0];
  Json j = {{"calibration", a.output},
            {"report", r.report_index.empty() ? Json(nullptr) : Json(r.report_index)},
            {"points", cal.corner_points},
            {"observations", cal.observations},
            {"levels", cal.levels},
            {"cycles", cal.cycles},
            {"complete_lattice", cal.complete},
            {"intensity_source", cal.intensity_source},
            {"noise_sigma_px", px.fit.diagnostics()[0].noise_sigma
                                   ? JsonNumber(*px.fit.diagnostics()[0].noise_sigma)
                                   : Json(nullptr)},
            {"forward", forward},
            {"inverse", inverse},
            {"tags_per_image", per_image},
            {"outliers", outliers},
            {"excluded_captures", excluded},
            {"notes", cal.notes},
            {"verdict", VerdictJson(r.verdict)},
            {"timings_ms", {{"detect", r.detect_ms}, {"fit", r.fit_ms}, {"total", r.total_ms}}}};
  std::printf("%s\n", j.dump(2).c_str());
}

void PrintPlaneText(const PlaneRun& r) {
  const plane::Calibration& cal = r.cal;
  const CalibrateArgs& a = r.a;
  int tags = 0;
  for (const detect::CaptureDetection& c : r.d.captures) tags += c.detection.tags_detected;
  std::printf(
      "orthocal calibrate: %zu captures, %d tags found in all, %d corner points, %d observations\n",
      r.d.captures.size(), tags, cal.corner_points, cal.observations);
  std::string levels;
  for (double l : cal.levels)
    levels += (levels.empty() ? "" : ", ") + std::to_string(l).substr(0, 6);
  std::printf("  levels %s, %d cycle(s), %s lattice, intensity from %s%s\n", levels.c_str(),
              cal.cycles, cal.complete ? "complete" : "incomplete", cal.intensity_source.c_str(),
              cal.dark_used ? " (+ dark frame as level 0)" : "");
  auto table = [](const char* title, const std::vector<plane::FittedComponent>& comps) {
    std::printf("  %s\n    %-10s %-8s %6s %10s %10s %10s %6s  %s\n", title, "component", "degrees",
                "terms", "RMS", "max", "LOO RMS", "outl.", "unit");
    for (const plane::FittedComponent& c : comps) {
      const ComponentDiagnostics& dg = c.fit.diagnostics()[0];
      const std::string deg = plane::DegreesLabel(c.degrees, c.board_total);
      std::printf("    %-10s %-8s %6d %10.4g %10.4g %10.4g %6d  %s\n", c.name.c_str(), deg.c_str(),
                  c.fit.map().exponents().size(), dg.rms, dg.max_abs, c.loo_rms, c.outliers,
                  c.unit.c_str());
    }
  };
  table("forward (board_x, board_y, level) ->", cal.forward);
  table(cal.inverse_inputs.size() == 3 ? "inverse (pixel_x, pixel_y, intensity) ->"
                                       : "inverse (pixel_x, pixel_y) ->",
        cal.inverse);
  if (!cal.Inverse("level")) {
    std::printf("  no level inverse: it needs an intensity and two levels (or a dark frame)\n");
  }
  for (const plane::Outlier& o : cal.outliers) {
    std::printf(
        "  outlier excluded: %s, %s tag %d corner %d, leave-one-out residual %.3g (robust sigma "
        "%.3g)\n",
        o.component.c_str(), o.image.c_str(), o.tag_id, o.corner, o.loo_residual, o.sigma);
  }
  for (const plane::ExcludedCapture& x : cal.excluded_captures) {
    std::printf("  capture excluded: %s: %s\n", x.image.c_str(), x.reason.c_str());
  }
  for (const std::string& n : cal.notes) std::printf("  note: %s\n", n.c_str());
  PrintVerdict(r.verdict);
  std::printf("  detection %.0f ms, fits %.0f ms\n", r.detect_ms, r.fit_ms);
  std::printf("wrote %s\n", io::Shown(a.output).c_str());
  if (!r.report_index.empty()) std::printf("wrote the report %s\n", r.report_index.c_str());
}

int RunCalibrate(const CalibrateArgs& a) {
  const auto t0 = std::chrono::steady_clock::now();
  auto ms = [](std::chrono::steady_clock::time_point since) { return MsSince(since); };
  plane::CalibrationOptions options;
  if (!(a.q >= 0) || !std::isfinite(a.q))
    throw InputError("--q must be a finite number >= 0 (the prior's weight in observations)");
  if (!(a.outlier_sigma >= 0) || !std::isfinite(a.outlier_sigma)) {
    throw InputError("--outlier-sigma must be a finite number >= 0 (0 keeps every point)");
  }
  options.q = a.q;
  options.outlier_sigma = a.outlier_sigma;
  options.use_dark = !a.no_dark;
  io::CheckNotAnInput(a.output, a.manifest);
  io::CheckOutputFile(a.output, "-o");
  if (!a.report.empty()) io::CheckOutputFolder(a.report, "--report");
  detect::CaptureManifest manifest;
  const detect::ManifestDetection d = ReadDetections(a.manifest, a.input, "calibrate", &manifest);
  for (const detect::ManifestImage& m : manifest.captures) io::CheckNotAnInput(a.output, m.path);
  const double detect_ms = ms(t0);
  if (detect::IsRig(d)) return RunRigCalibration(a, d, manifest, detect_ms);
  if (!a.reference.empty())
    throw InputError("--reference " + a.reference + ": the input is one camera's, not a rig's");
  if (d.multi_pose) return RunCameraCalibration(a, d, manifest, detect_ms);
  options.forward_degrees = plane::ParseDegrees(a.degrees, "--degrees");
  options.inverse_degrees = plane::ParseDegrees(a.inverse_degrees, "--inverse-degrees");
  const bool tty = isatty(fileno(stderr));
  const auto t1 = std::chrono::steady_clock::now();
  const plane::Calibration cal = plane::Calibrate(d, options, [&](const std::string& m) {
    if (tty) std::fprintf(stderr, "orthocal calibrate: %s\n", m.c_str());
  });
  const double fit_ms = ms(t1);
  io::WriteFileAtomically(a.output, plane::ToJson(cal));
  const verdict::Verdict verdict = verdict::PlaneVerdict(cal, d);
  std::string report_index;
  if (!a.report.empty()) report_index = report::WriteCalibrationReport(a.report, cal, d, verdict);

  const PlaneRun run{a, cal, d, verdict, report_index, detect_ms, fit_ms, ms(t0)};
  if (a.json) {
    PrintPlaneJson(run);
  } else {
    PrintPlaneText(run);
  }
  return kExitOk;
}

}  // namespace

Command AddCalibrateCommand(CLI::App& app) {
  auto a = std::make_shared<CalibrateArgs>();
  CLI::App* sub = app.add_subcommand("calibrate",
                                     "Calibrate from a capture manifest: detect every tag, fit the "
                                     "forward map (board, level -> pixel, "
                                     "intensity) and the inverse map (pixel, intensity -> board, "
                                     "level) with the orthonormal recursive "
                                     "estimator, and write calib.json.");
  sub->add_option("manifest", a->manifest,
                  "Capture manifest (.json), or a corner file: orthocal detections (.json), a "
                  "corners CSV (.csv) or mrcal's "
                  "corners.vnl. One pose gives the plane model; several poses (\"pose\" ids) give "
                  "the camera model")
      ->required();
  sub->add_option("-o,--output", a->output, "Write the calibration here (calib.json)")->required();
  sub->add_option("--degrees", a->degrees,
                  "One pose: forward degrees S1,S2,S3 (board x, board y, level) for every "
                  "component. Many views: the lens's "
                  "total degree D, or D,L with its degree in level. 'auto': chosen by "
                  "cross-validation (leave one tag out; "
                  "for many views, leave one view out)")
      ->capture_default_str();
  sub->add_option("--inverse-degrees", a->inverse_degrees,
                  "Inverse degrees S1,S2,S3 (pixel x, pixel y, intensity), or 'auto'")
      ->capture_default_str();
  sub->add_option("--q", a->q,
                  "Prior weight q of the estimator, in observations (0: least squares)")
      ->capture_default_str()
      ->check(NumberIn(0, 1e12));
  sub->add_option("--outlier-sigma", a->outlier_sigma,
                  "Exclude observations whose leave-one-out residual exceeds this many robust "
                  "sigmas (0: keep all)")
      ->capture_default_str()
      ->check(NumberIn(0, 1e6));
  sub->add_flag("--no-dark", a->no_dark,
                "Do not use the dark frame (a flat at level 0) as the intensity's level 0");
  sub->add_option("--report", a->report, "Write figures and index.html into this folder");
  sub->add_option("--core", a->core,
                  "Many views: the core projection of the lens model (pinhole, equidistant, "
                  "stereographic), or 'auto' "
                  "(chosen with the degree by cross-validation over views)")
      ->capture_default_str();
  sub->add_option("--init", a->init,
                  "Many views: the start. 'auto': orthocal's own (radial alignment and a "
                  "generic radial model, any lens to past 180 degrees, no OpenCV); OpenCV's: "
                  "'rational' (calibrateCamera), 'fisheye' (cv::fisheye) or 'opencv' (fisheye "
                  "too when the rational fit is poor or the views reach 60 degrees)")
      ->capture_default_str();
  sub->add_option("--reference", a->reference,
                  "A rig (captures that name their camera): the camera whose frame is the rig's "
                  "(default: the first camera named)");
  sub->add_flag("--crosscheck", a->crosscheck,
                "Many views: also refine every pose and coefficient jointly with Ceres from the "
                "same start, and report how far "
                "that projection is from the alternation's");
  AddInputOptions(sub, &a->input);
  sub->add_flag("--json", a->json, "Print a JSON summary on stdout");
  sub->footer(
      "Examples:\n"
      "  orthocal calibrate testdata/demo/manifest.json -o calib.json --report report/\n"
      "  orthocal calibrate corners.csv --image-size 960x720 -o calib.json   # many views, corners "
      "from elsewhere");
  return {sub, [a]() { return RunCalibrate(*a); }};
}

}  // namespace orthocal::cli
