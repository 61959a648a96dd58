#pragma once
// Shared plumbing of the orthocal command-line tool: subcommand registration and exit codes.
//
// Exit codes (README.md, "Commands"): 0 ok, 1 runtime failure, 2 bad usage or bad input.

#include <functional>
#include <string>
#include <utility>
#include <vector>

#include <CLI/CLI.hpp>

#include "orthocal/camera/camera_calibration.h"
#include "orthocal/detect/manifest_detection.h"
#include "orthocal/model/calibration_file.h"

namespace orthocal::cli {

constexpr int kExitOk = 0;
constexpr int kExitFailure = 1;
constexpr int kExitBadInput = 2;

// A subcommand: its CLI11 app, and what runs when it was chosen. run returns the exit code.
struct Command {
  CLI::App* app = nullptr;
  std::function<int()> run;
};

// Each subcommand registers itself on the top-level app.
Command AddPaperCommand(CLI::App& app);
Command AddTargetCommand(CLI::App& app);
Command AddSimulateCommand(CLI::App& app);
Command AddDetectCommand(CLI::App& app);
Command AddCalibrateCommand(CLI::App& app);
Command AddUndistortCommand(CLI::App& app);
Command AddMapCommand(CLI::App& app);
Command AddCompareCommand(CLI::App& app);
Command AddExportCommand(CLI::App& app);
Command AddInitCommand(CLI::App& app);

// The detections of a command's input: a capture manifest (detected here, with progress on a
// terminal), or a corner file from elsewhere (orthocal detections .json, corners .csv, mrcal
// corners .vnl). `image_size` ("WxH" or empty) and `target` (a spec file or empty) serve corner
// files; `command` names the caller in progress lines. The manifest, when there is one, is
// returned in *manifest (its path empty otherwise).
struct InputOptions {
  std::string image_size;
  std::string target;
};
detect::ManifestDetection ReadDetections(const std::string& input, const InputOptions& options,
                                         const std::string& command,
                                         detect::CaptureManifest* manifest = nullptr);
// --degrees and --core for a camera model: "auto", or "D[+rR][,L]" (the total degree D over u,
// radial terms up to degree R beyond it, the degree L in level); a core name or "auto".
void ParseCameraOptions(const std::string& degrees, const std::string& core,
                        camera::CameraCalibrationOptions* o);

// A flag's value check: a finite number in [lo, hi] ("nan", "inf" and out-of-range values are
// refused with the flag named, instead of silently becoming a default).
CLI::Validator NumberIn(double lo, double hi);
// A whole number in [lo, hi] (refuses "-1" for a seed, "2.5", "1e3").
CLI::Validator IntegerIn(long long lo, long long hi);

// A calib.json, one camera of a rig taken out when `camera` (--camera) is given. A rig's file
// without --camera is an InputError saying to give it, unless `rig_ok` (the command reads rigs).
model::CalibrationFile LoadCalibrationFor(const std::string& path, const std::string& camera,
                                          bool rig_ok = false);
// A rig's stereo pair (left, right): the cameras of --pair "A,B" (`pair`), or without it the
// rig's two cameras, the reference first. InputError for ids not in the rig, one camera twice, or
// a rig of more cameras without --pair; `calibration` names the file.
std::pair<size_t, size_t> StereoPairOf(const model::RigModel& rig, const std::string& pair,
                                       const std::string& calibration);
// Registers --camera (one camera of a rig's calib.json) on a subcommand.
void AddCameraOption(CLI::App* app, std::string* camera);

// Registers --image-size and --target on a subcommand.
void AddInputOptions(CLI::App* app, InputOptions* options);

// A message made safe to print as one line: trailing space dropped, newlines, tabs, control
// characters and bytes that are not UTF-8 escaped.
std::string OneLine(const std::string& text);

// Parses argv, runs the chosen subcommand, and maps every error to one line on stderr and its
// exit code.
int RunMain(int argc, char** argv);

}  // namespace orthocal::cli
