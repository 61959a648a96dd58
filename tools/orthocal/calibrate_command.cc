// orthocal calibrate: detect → lattice → forward and inverse fits → calib.json [+ report].
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <memory>
#include <string>

#include <nlohmann/json.hpp>

#include "cli_support.h"
#include "orthocal/calib/calibration.h"
#include "orthocal/calib/calibration_file.h"
#include "orthocal/core/error.h"
#include "orthocal/detect/manifest_detection.h"
#include "orthocal/io/atomic_file.h"
#include "orthocal/report/calibration_report.h"

namespace orthocal::cli {
namespace {

struct CalibrateArgs {
  std::string manifest;
  std::string output;
  std::string degrees = "auto";
  std::string inverse_degrees = "auto";
  double q = 0;
  double outlier_sigma = 6;
  std::string report;
  bool json = false;
  bool no_dark = false;
};

using Json = nlohmann::ordered_json;

Json Number(double v) { return std::isfinite(v) ? Json(v) : Json(nullptr); }

Json ComponentSummary(const calib::FittedComponent& c) {
  const ComponentDiagnostics& d = c.fit.diagnostics()[0];
  return {{"name", c.name}, {"unit", c.unit}, {"degrees", c.degrees},
          {"board_total_degree", c.board_total >= 0 ? Json(c.board_total) : Json(nullptr)}, {"terms", c.fit.map().exponents().size()},
          {"observations", c.fit.observations()}, {"rms", Number(d.rms)}, {"max", Number(d.max_abs)},
          {"loo_rms", Number(c.loo_rms)}, {"noise_sigma", d.noise_sigma ? Number(*d.noise_sigma) : Json(nullptr)},
          {"outliers", c.outliers}};
}

int RunCalibrate(const CalibrateArgs& a) {
  const auto t0 = std::chrono::steady_clock::now();
  auto ms = [](std::chrono::steady_clock::time_point since) {
    return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - since).count();
  };
  calib::CalibrationOptions options;
  options.forward_degrees = calib::ParseDegrees(a.degrees, "--degrees");
  options.inverse_degrees = calib::ParseDegrees(a.inverse_degrees, "--inverse-degrees");
  if (!(a.q >= 0) || !std::isfinite(a.q)) throw InputError("--q must be a finite number >= 0 (the prior's weight in observations)");
  if (!(a.outlier_sigma >= 0) || !std::isfinite(a.outlier_sigma)) {
    throw InputError("--outlier-sigma must be a finite number >= 0 (0 keeps every point)");
  }
  options.q = a.q;
  options.outlier_sigma = a.outlier_sigma;
  options.use_dark = !a.no_dark;
  const detect::CaptureManifest manifest = detect::LoadManifest(a.manifest);
  io::CheckNotAnInput(a.output, a.manifest);
  for (const detect::ManifestImage& m : manifest.captures) io::CheckNotAnInput(a.output, m.path);
  const bool tty = isatty(fileno(stderr));
  const detect::ManifestDetection d = detect::DetectManifest(manifest, {}, [&](int done, int total) {
    if (tty) std::fprintf(stderr, "\rorthocal calibrate: detecting, image %d of %d", done, total);
  });
  if (tty) std::fprintf(stderr, "\n");
  const double detect_ms = ms(t0);
  const auto t1 = std::chrono::steady_clock::now();
  const calib::Calibration cal = calib::Calibrate(d, options, [&](const std::string& m) {
    if (tty) std::fprintf(stderr, "orthocal calibrate: %s\n", m.c_str());
  });
  const double fit_ms = ms(t1);
  io::WriteFileAtomically(a.output, calib::ToJson(cal));
  std::string report_index;
  if (!a.report.empty()) report_index = report::WriteCalibrationReport(a.report, cal, d);

  int tags = 0;
  Json per_image = Json::array();
  for (const detect::CaptureDetection& c : d.captures) {
    tags += c.detection.tags_detected;
    per_image.push_back({{"image", c.image}, {"level", c.level}, {"tags", c.detection.tags_detected},
                         {"corners", c.detection.corners.size()}});
  }
  if (a.json) {
    Json forward = Json::array(), inverse = Json::array(), outliers = Json::array();
    for (const auto& c : cal.forward) forward.push_back(ComponentSummary(c));
    for (const auto& c : cal.inverse) inverse.push_back(ComponentSummary(c));
    for (const auto& o : cal.outliers) {
      outliers.push_back({{"component", o.component}, {"image", o.image}, {"tag_id", o.tag_id}, {"corner", o.corner},
                          {"loo_residual", o.loo_residual}});
    }
    const calib::FittedComponent& px = cal.forward[0];
    Json j = {{"calibration", a.output},
              {"report", report_index.empty() ? Json(nullptr) : Json(report_index)},
              {"points", cal.corner_points},
              {"observations", cal.observations},
              {"levels", cal.levels},
              {"cycles", cal.cycles},
              {"complete_lattice", cal.complete},
              {"intensity_source", cal.intensity_source},
              {"noise_sigma_px", px.fit.diagnostics()[0].noise_sigma ? Number(*px.fit.diagnostics()[0].noise_sigma) : Json(nullptr)},
              {"forward", forward},
              {"inverse", inverse},
              {"tags_per_image", per_image},
              {"outliers", outliers},
              {"timings_ms", {{"detect", detect_ms}, {"fit", fit_ms}, {"total", ms(t0)}}}};
    std::printf("%s\n", j.dump(2).c_str());
    return kExitOk;
  }
  std::printf("orthocal calibrate: %zu captures, %d tags found in all, %d corner points, %d observations\n",
              d.captures.size(), tags, cal.corner_points, cal.observations);
  std::string levels;
  for (double l : cal.levels) levels += (levels.empty() ? "" : ", ") + std::to_string(l).substr(0, 6);
  std::printf("  levels %s, %d cycle(s), %s lattice, intensity from %s%s\n", levels.c_str(), cal.cycles,
              cal.complete ? "complete" : "incomplete", cal.intensity_source.c_str(),
              cal.dark_used ? " (+ dark frame as level 0)" : "");
  auto table = [](const char* title, const std::vector<calib::FittedComponent>& comps) {
    std::printf("  %s\n    %-10s %-8s %6s %10s %10s %10s %6s  %s\n", title, "component", "degrees", "terms", "RMS",
                "max", "LOO RMS", "outl.", "unit");
    for (const calib::FittedComponent& c : comps) {
      const ComponentDiagnostics& dg = c.fit.diagnostics()[0];
      const std::string deg = calib::DegreesLabel(c.degrees, c.board_total);
      std::printf("    %-10s %-8s %6d %10.4g %10.4g %10.4g %6d  %s\n", c.name.c_str(), deg.c_str(),
                  c.fit.map().exponents().size(), dg.rms, dg.max_abs, c.loo_rms, c.outliers, c.unit.c_str());
    }
  };
  table("forward (board_x, board_y, level) ->", cal.forward);
  table(cal.inverse_inputs.size() == 3 ? "inverse (pixel_x, pixel_y, intensity) ->" : "inverse (pixel_x, pixel_y) ->",
        cal.inverse);
  if (!cal.Inverse("level")) {
    std::printf("  no level inverse: it needs an intensity and two levels (or a dark frame)\n");
  }
  for (const calib::Outlier& o : cal.outliers) {
    std::printf("  outlier excluded: %s, %s tag %d corner %d, leave-one-out residual %.3g (robust sigma %.3g)\n",
                o.component.c_str(), o.image.c_str(), o.tag_id, o.corner, o.loo_residual, o.sigma);
  }
  std::printf("  detection %.0f ms, fits %.0f ms\n", detect_ms, fit_ms);
  std::printf("wrote %s\n", a.output.c_str());
  if (!report_index.empty()) std::printf("wrote the report %s\n", report_index.c_str());
  return kExitOk;
}

}  // namespace

Command AddCalibrateCommand(CLI::App& app) {
  auto a = std::make_shared<CalibrateArgs>();
  CLI::App* sub = app.add_subcommand(
      "calibrate",
      "Calibrate from a capture manifest: detect every tag, fit the forward map (board, level -> pixel, "
      "intensity) and the inverse map (pixel, intensity -> board, level) with the orthonormal recursive "
      "estimator, and write calib.json.");
  sub->add_option("manifest", a->manifest, "Capture manifest (.json)")->required();
  sub->add_option("-o,--output", a->output, "Write the calibration here (calib.json)")->required();
  sub->add_option("--degrees", a->degrees,
                  "Forward degrees S1,S2,S3 (board x, board y, level) for every component, or 'auto' "
                  "(per component, lowest leave-one-tag-out error)")
      ->capture_default_str();
  sub->add_option("--inverse-degrees", a->inverse_degrees,
                  "Inverse degrees S1,S2,S3 (pixel x, pixel y, intensity), or 'auto'")
      ->capture_default_str();
  sub->add_option("--q", a->q, "Prior weight q of the estimator, in observations (0: least squares)")->capture_default_str();
  sub->add_option("--outlier-sigma", a->outlier_sigma,
                  "Exclude observations whose leave-one-out residual exceeds this many robust sigmas (0: keep all)")
      ->capture_default_str();
  sub->add_flag("--no-dark", a->no_dark, "Do not use the dark frame (a flat at level 0) as the intensity's level 0");
  sub->add_option("--report", a->report, "Write figures and index.html into this folder");
  sub->add_flag("--json", a->json, "Print a JSON summary on stdout");
  return {sub, [a]() { return RunCalibrate(*a); }};
}

}  // namespace orthocal::cli
