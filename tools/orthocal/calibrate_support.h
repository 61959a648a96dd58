#pragma once
// What orthocal calibrate's two files share: calibrate_command.cc (one pose, one camera) and
// rig_calibrate.cc (a rig).

#include <chrono>
#include <cmath>
#include <string>

#include <nlohmann/json.hpp>

#include "cli_support.h"
#include "orthocal/camera/camera_calibration.h"
#include "orthocal/detect/capture_manifest.h"
#include "orthocal/detect/manifest_detection.h"
#include "orthocal/verdict/quality_verdict.h"

namespace orthocal::cli {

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
  InputOptions input;
  // The camera model (many views).
  std::string core = "auto";
  std::string init = "auto";
  bool crosscheck = false;
  std::string reference;  // a rig's reference camera (default: the first)
};

using CalibrateJson = nlohmann::ordered_json;

// A number JSON can hold: null for one that is not finite.
inline CalibrateJson JsonNumber(double v) {
  return std::isfinite(v) ? CalibrateJson(v) : CalibrateJson(nullptr);
}

inline double MsSince(std::chrono::steady_clock::time_point since) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - since)
      .count();
}

// The verdict as --json prints it, and as the text lists it.
CalibrateJson VerdictJson(const verdict::Verdict& v);
void PrintVerdict(const verdict::Verdict& v);

// The camera model's options from the command line.
camera::CameraCalibrationOptions CameraOptionsOf(const CalibrateArgs& a);

// Captures that name their cameras: a rig (calib.json version 2, "model": "rig").
// `manifest` has no path for a corners file.
int RunRigCalibration(const CalibrateArgs& a, const detect::ManifestDetection& d,
                      const detect::CaptureManifest& manifest, double detect_ms);

}  // namespace orthocal::cli
