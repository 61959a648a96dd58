// orthocal compare: the estimator against Ceres and the classical solvers, on held-out points.
#include <unistd.h>

#include <cstdio>
#include <memory>
#include <string>

#include "cli_support.h"
#include "orthocal/compare/comparison.h"
#include "orthocal/core/error.h"
#include "orthocal/detect/manifest_detection.h"
#include "orthocal/io/atomic_file.h"
#include "orthocal/plane/calibration.h"
#include "orthocal/report/comparison_report.h"

namespace orthocal::cli {
namespace {

struct CompareArgs {
  std::string manifest;
  bool json = false;
  std::string report;
  int folds = 5;
  std::string degrees = "auto";
  double outlier_sigma = 6;
  std::string only;
  InputOptions input;
  std::string core = "auto";
};

int RunCompare(const CompareArgs& a) {
  if (!a.report.empty()) io::CheckOutputFolder(a.report, "--report");
  compare::CompareOptions options;
  options.folds = a.folds;
  options.outlier_sigma = a.outlier_sigma;
  if (!(a.outlier_sigma > 0) || !std::isfinite(a.outlier_sigma)) {
    throw InputError("--outlier-sigma " + std::to_string(a.outlier_sigma) +
                     ": give a positive number of robust sigmas (calibrate's default is 6)");
  }
  if (!a.only.empty()) {
    if (a.only != "geometry" && a.only != "photometry")
      throw InputError("--only '" + a.only + "': give geometry or photometry");
    options.geometry = a.only == "geometry";
    options.photometry = a.only == "photometry";
  }
  detect::CaptureManifest manifest;
  const detect::ManifestDetection d = ReadDetections(a.manifest, a.input, "compare", &manifest);
  const bool tty = isatty(fileno(stderr));
  if (d.multi_pose) {
    ParseCameraOptions(a.degrees, a.core, &options.camera);
    options.camera.outlier_sigma = a.outlier_sigma;
  } else {
    if (a.core != "auto")
      throw InputError("--core is for a set of many views; one pose is fitted on the board plane");
    options.degrees = plane::ParseDegrees(a.degrees, "--degrees");
  }
  const compare::Comparison c = compare::Compare(manifest, d, options, [&](const std::string& m) {
    if (tty) std::fprintf(stderr, "orthocal compare: %s\n", m.c_str());
  });
  std::string index;
  if (!a.report.empty()) index = report::WriteComparisonReport(a.report, c);
  if (a.json) {
    std::printf("%s", compare::ToJson(c).c_str());
    return kExitOk;
  }
  std::printf("%s", compare::ToText(c).c_str());
  if (!index.empty()) std::printf("wrote the report %s\n", index.c_str());
  return kExitOk;
}

}  // namespace

Command AddCompareCommand(CLI::App& app) {
  auto a = std::make_shared<CompareArgs>();
  CLI::App* sub = app.add_subcommand(
      "compare",
      "Compare orthocal's estimator with Ceres (the same polynomial, plain and robust) and the "
      "classical solvers "
      "(OpenCV's camera models, flat-field division, OpenCV's response calibration) on the same "
      "detections, "
      "scored on held-out tags (geometry, K-fold) and held-out levels (photometry).");
  sub->add_option("manifest", a->manifest,
                  "Capture manifest (.json), or a corner file (orthocal detections .json, corners "
                  ".csv, mrcal corners .vnl); "
                  "a set with several poses is compared view by view")
      ->required();
  sub->add_flag("--json", a->json,
                "Print the table as JSON on stdout (rows: method, kind, params, fit_rms, "
                "heldout_rms, heldout_max, fit_ms)");
  sub->add_option("--report", a->report,
                  "Write index.html with the tables and bars into this folder");
  sub->add_option("--folds", a->folds,
                  "Geometry folds K: tags in id order (views, for a multi-view set) go round-robin "
                  "into K folds")
      ->capture_default_str()
      ->check(IntegerIn(2, 1000));
  sub->add_option("--degrees", a->degrees,
                  "orthocal's forward degrees S1,S2,S3 in every fold (one pose), or the lens's "
                  "degrees D[+rR][,L] (many views, "
                  "as calibrate takes them), or 'auto' (chosen per fold)")
      ->capture_default_str();
  sub->add_option("--core", a->core,
                  "Many views: orthocal's core projection in every fold, or 'auto'")
      ->capture_default_str();
  sub->add_option("--outlier-sigma", a->outlier_sigma,
                  "Outlier threshold, in robust sigmas: orthocal-rejecting's (one pose), "
                  "orthocal's (many views)")
      ->capture_default_str()
      ->check(NumberIn(1e-6, 1e6));
  sub->add_option("--only", a->only, "Compare only 'geometry' or 'photometry'");
  AddInputOptions(sub, &a->input);
  sub->footer(
      "Example:\n"
      "  orthocal compare testdata/demo/manifest.json --report compare/   # orthocal against "
      "OpenCV, flat fields, mrcal");
  return {sub, [a]() { return RunCompare(*a); }};
}

}  // namespace orthocal::cli
