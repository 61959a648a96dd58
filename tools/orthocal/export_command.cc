// orthocal export: a calibration in another tool's format (OpenCV, Kalibr, mrcal, ROS, remap maps).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "cli_support.h"
#include "orthocal/core/error.h"
#include "orthocal/interop/camera_export.h"
#include "orthocal/interop/rig_export.h"
#include "orthocal/io/atomic_file.h"
#include "orthocal/model/calibration_file.h"

namespace orthocal::cli {
namespace {

struct ExportArgs {
  std::string calibration;
  std::string camera;  // one camera of a rig
  std::string format;
  std::string output;
  std::string model = "auto";
  double max_rms = 0.1;
  bool force = false;
  double level = NAN;
  double alpha = 0;
  std::string pair;  // a rig's stereo pair "A,B"
};

using interop::ClassicalModel;

bool EndsWith(const std::string& s, const std::string& tail) {
  return s.size() >= tail.size() && s.compare(s.size() - tail.size(), tail.size(), tail) == 0;
}

double CheckedLevel(const ExportArgs& a, const std::vector<double>& levels, double fallback) {
  if (std::isnan(a.level)) return fallback;
  if (levels.empty() || a.level < levels.front() - 1e-9 || a.level > levels.back() + 1e-9) {
    throw InputError("--level " + std::to_string(a.level) +
                     " is outside the calibrated levels of " + a.calibration);
  }
  return a.level;
}

int ExportMaps(const ExportArgs& a, const model::CalibrationFile& file) {
  const bool npy = EndsWith(a.output, ".npy");
  if (!npy && !EndsWith(a.output, ".yml") && !EndsWith(a.output, ".yaml")) {
    throw InputError("-o " + a.output +
                     ": --format maps writes .npy (one float32 array H×W×2, cv2.remap's map1) or "
                     ".yml (OpenCV FileStorage mapx, mapy); name the output so");
  }
  interop::RemapMaps maps;
  if (file.kind() == model::ModelKind::kCamera) {
    const model::CameraModel& m = file.camera();
    maps = interop::CameraRemapMaps(m, a.alpha, CheckedLevel(a, m.levels, m.DefaultLevel()));
  } else {
    const model::PlaneModel& m = file.plane();
    maps = interop::PlaneRemapMaps(
        m, CheckedLevel(a, m.levels, m.levels.empty() ? 1.0 : m.levels.back()));
  }
  io::WriteFileAtomically(
      a.output, npy ? interop::NpyMaps(maps) : interop::OpenCvMapsYaml(maps, a.calibration));
  std::printf(
      "orthocal export: remap maps %dx%d, orthocal's projection at every pixel (%.2g px at most "
      "from "
      "evaluating it exactly); wrote %s\n",
      maps.map_x.cols, maps.map_x.rows, maps.interpolation_max, io::Shown(a.output).c_str());
  if (maps.has_camera_matrix) {
    std::printf(
        "  output camera matrix: fx %.4f fy %.4f cx %.4f cy %.4f (alpha %g), no distortion\n",
        maps.camera_matrix(0, 0), maps.camera_matrix(1, 1), maps.camera_matrix(0, 2),
        maps.camera_matrix(1, 2), a.alpha);
  }
  std::printf("  use: %s\n",
              npy ? "m = numpy.load(path); out = cv2.remap(image, m, None, cv2.INTER_LINEAR)"
                  : "cv::FileStorage(path, READ)[\"mapx\"], [\"mapy\"] into cv::remap");
  return kExitOk;
}

std::vector<ClassicalModel> Candidates(const ExportArgs& a) {
  if (a.model == "auto") return interop::ExportCandidates(a.format, "--format");
  const auto chosen = interop::ExportModelFromName(a.model);
  if (!chosen) {
    throw InputError(
        "--model '" + a.model +
        "': give auto, opencv-radtan-4, opencv-5, opencv-rational-8 or opencv-fisheye-4");
  }
  return {*chosen};
}

// A rig: opencv a stereo yml and kalibr one camchain (-o a file), mrcal and ros a file per
// camera (-o a folder).
int ExportRig(const ExportArgs& a, const model::RigModel& rig) {
  if (a.format == "maps") {
    throw InputError(a.calibration + " is a rig of the cameras " + rig.Ids() +
                     "; --format maps writes one camera's maps: choose it with --camera");
  }
  const bool per_camera = a.format == "mrcal" || a.format == "ros";
  if (per_camera) {
    io::CheckOutputFolder(a.output, "-o");
  } else {
    io::CheckOutputFile(a.output, "-o");
  }
  const interop::RigClassical r = interop::FitRigClassical(rig, a.level, Candidates(a));
  for (size_t c = 0; c < r.ids.size(); ++c) {
    const model::CameraModel& m = rig.cameras[c].model;
    CheckedLevel(a, m.levels, m.DefaultLevel());
    const interop::ClassicalFit& f = r.fit(c);
    std::printf(
        "  %-10s %s %.4f px RMS, %.4f px max from orthocal's projection (%.0f %% of the "
        "frame); fx %.4f fy %.4f cx %.4f cy %.4f\n",
        r.ids[c].c_str(), model::ClassicalModelName(f.model).c_str(), f.rms, f.max,
        100 * f.covered_fraction, f.fx, f.fy, f.cx, f.cy);
    if (!(f.rms <= a.max_rms) && !a.force) {
      char buf[512];
      std::snprintf(buf, sizeof buf,
                    "camera %s: %s is %.4f px RMS from orthocal's projection over the covered "
                    "frame, beyond --max-rms %g px; nothing was written. Give --force to write it "
                    "anyway, or --model another model",
                    r.ids[c].c_str(), model::ClassicalModelName(f.model).c_str(), f.rms, a.max_rms);
      throw InputError(buf);
    }
  }
  for (size_t c = 0; c < r.ids.size(); ++c) {
    if (static_cast<int>(c) == r.reference) continue;
    const Eigen::AngleAxisd turn(r.R(static_cast<size_t>(r.reference), c));
    std::printf("  %s from %s in the exported frames: |T| %.6f %s, rotation %.4f deg\n",
                r.ids[c].c_str(), r.ids[static_cast<size_t>(r.reference)].c_str(),
                r.T(static_cast<size_t>(r.reference), c).norm(), r.units.c_str(),
                turn.angle() * 180 / M_PI);
  }
  std::vector<std::pair<std::string, std::string>> files;  // path, text
  if (a.format == "kalibr") {
    files.emplace_back(a.output, interop::KalibrRigCamchain(r, a.calibration));
  } else if (a.format == "mrcal") {
    for (size_t c = 0; c < r.ids.size(); ++c) {
      files.emplace_back((std::filesystem::path(a.output) / (r.ids[c] + ".cameramodel")).string(),
                         interop::MrcalRigCameraModel(r, c, a.calibration));
    }
  } else {
    const auto [left, right] = StereoPairOf(rig, a.pair, a.calibration);
    const interop::StereoRectification s = interop::RectifyStereo(r, left, right, a.alpha);
    if (a.format == "opencv") {
      files.emplace_back(a.output, interop::OpenCvStereoYaml(r, left, right, s, a.calibration));
    } else {
      for (int side = 0; side < 2; ++side) {
        const std::string& id = r.ids[side == 0 ? left : right];
        files.emplace_back((std::filesystem::path(a.output) / (id + ".yaml")).string(),
                           interop::RosRigCameraInfo(r, left, right, side, s, a.calibration));
      }
    }
    std::printf("  rectified (OpenCV's stereoRectify, alpha %g): P2's baseline term %.4f px·%s\n",
                a.alpha, s.P2(0, 3), r.units.c_str());
  }
  if (per_camera) std::filesystem::create_directories(a.output);
  for (const auto& [path, text] : files) {
    io::CheckNotAnInput(path, a.calibration);
    io::WriteFileAtomically(path, text);
    std::printf("wrote %s\n", io::Shown(path).c_str());
  }
  return kExitOk;
}

int RunExport(const ExportArgs& a) {
  const std::vector<std::string> formats = {"opencv", "kalibr", "mrcal", "ros", "maps"};
  if (std::find(formats.begin(), formats.end(), a.format) == formats.end()) {
    throw InputError("--format '" + a.format + "': give opencv, kalibr, mrcal, ros or maps");
  }
  io::CheckNotAnInput(a.output, a.calibration);
  const model::CalibrationFile file =
      LoadCalibrationFor(a.calibration, a.camera, a.format != "maps");
  if (file.kind() == model::ModelKind::kRig) return ExportRig(a, file.rig());
  if (!a.pair.empty())
    throw InputError("--pair " + a.pair + ": " + a.calibration + " is not a rig's calibration");
  io::CheckOutputFile(a.output, "-o");
  if (a.format == "maps") return ExportMaps(a, file);
  if (file.kind() != model::ModelKind::kCamera) {
    throw InputError(
        a.calibration + " is the plane model of one board pose; --format " + a.format +
        " needs a camera model calibrated from many views (a manifest with \"poses\": \"multi\"); "
        "--format maps writes this one's remap maps");
  }
  const model::CameraModel& m = file.camera();
  const double level = CheckedLevel(a, m.levels, m.DefaultLevel());
  const std::vector<ClassicalModel> candidates = Candidates(a);
  const interop::ClassicalChoice choice = interop::ChooseClassical(m, level, candidates);
  const std::vector<interop::ClassicalFit>& fits = choice.fits;
  const size_t pick = choice.chosen;
  const interop::ClassicalFit& f = choice.fit();
  // ExportText refuses a model the format cannot hold.
  const std::string text = interop::ExportText(a.format, f, a.calibration);
  for (size_t i = 0; i < fits.size() && fits.size() > 1; ++i) {
    std::printf("  %s %-18s %.4f px RMS, %.4f px max\n", i == pick ? "chose" : "tried",
                model::ClassicalModelName(fits[i].model).c_str(), fits[i].rms, fits[i].max);
  }
  if (f.unrepresentable > 0) {
    std::printf(
        "  warning: %d covered grid pixels see rays at or past 90 degrees from the axis, which %s "
        "cannot hold; "
        "they are not in the figures\n",
        f.unrepresentable, model::ClassicalModelName(f.model).c_str());
  }
  if (!(f.rms <= a.max_rms) && !a.force) {
    char buf[512];
    std::snprintf(buf, sizeof buf,
                  "%s is %.4f px RMS (%.4f px max) from orthocal's projection over the covered "
                  "frame, beyond --max-rms "
                  "%g px; nothing was written. Give --force to write it anyway, or --format maps "
                  "for the exact maps",
                  model::ClassicalModelName(f.model).c_str(), f.rms, f.max, a.max_rms);
    throw InputError(buf);
  }
  io::WriteFileAtomically(a.output, text);
  std::printf(
      "orthocal export: %s fitted to orthocal's projection at level %g over %d pixels of the "
      "covered frame "
      "(%.0f %% of the frame): %.4f px RMS, %.4f px max%s; wrote %s\n",
      model::ClassicalModelName(f.model).c_str(), level, f.points, 100 * f.covered_fraction, f.rms,
      f.max, f.rms > a.max_rms ? " (beyond --max-rms, written because of --force)" : "",
      io::Shown(a.output).c_str());
  std::printf(
      "  fx %.4f fy %.4f cx %.4f cy %.4f; its camera frame is orthocal's rotated by %.4f deg\n",
      f.fx, f.fy, f.cx, f.cy, f.rotation.norm() * 180 / M_PI);
  return kExitOk;
}

}  // namespace

Command AddExportCommand(CLI::App& app) {
  auto a = std::make_shared<ExportArgs>();
  CLI::App* sub = app.add_subcommand(
      "export",
      "Write a calibration in another tool's format. opencv, kalibr, mrcal and ros hold a pinhole "
      "model with "
      "distortion coefficients, fitted to orthocal's projection over the covered frame; how far it "
      "is from "
      "orthocal's map (RMS and max px) is printed and written into the file, and beyond --max-rms "
      "nothing is "
      "written unless --force. maps writes orthocal's projection itself, for cv2.remap.");
  sub->add_option("calibration", a->calibration, "calib.json from orthocal calibrate")->required();
  AddCameraOption(sub, &a->camera);
  sub->add_option("--format", a->format,
                  "opencv (FileStorage yml), kalibr (camchain yaml), mrcal (.cameramodel), ros "
                  "(camera_info yaml), "
                  "maps (.npy or .yml remap maps)")
      ->required();
  sub->add_option("-o,--output", a->output, "The file to write ('-' for standard output)")
      ->required();
  sub->add_option("--model", a->model,
                  "auto (the simplest within 10 % of the best), opencv-radtan-4, opencv-5, "
                  "opencv-rational-8 or "
                  "opencv-fisheye-4")
      ->capture_default_str();
  sub->add_option("--max-rms", a->max_rms,
                  "Refuse a classical model farther than this from orthocal's map, px RMS")
      ->capture_default_str()
      ->check(NumberIn(0, 1e6));
  sub->add_flag("--force", a->force, "Write the classical model even beyond --max-rms");
  sub->add_option("--pair", a->pair,
                  "A rig of more than two cameras: the stereo pair A,B (left, right) that "
                  "--format opencv and ros write");
  sub->add_option("--level", a->level, "The level of the geometry (default: the top level)")
      ->check(NumberIn(-1e12, 1e12));
  sub->add_option("--alpha", a->alpha,
                  "maps of a camera model: 0 every output pixel sees the frame, 1 every source "
                  "pixel is kept")
      ->capture_default_str()
      ->check(NumberIn(0, 1));
  sub->footer(
      "Examples:\n"
      "  orthocal export calib.json --format opencv -o camera.yml\n"
      "  orthocal export calib.json --format kalibr --model opencv-fisheye-4 -o camchain.yaml\n"
      "  orthocal export calib.json --format maps -o maps.npy   # then cv2.remap(img, "
      "numpy.load('maps.npy'), None, "
      "cv2.INTER_LINEAR)\n"
      "  orthocal export rig.json --format opencv -o stereo.yml  # a rig: K1 D1 K2 D2 R T E F R1 "
      "R2 P1 P2 Q\n"
      "  orthocal export rig.json --format kalibr -o camchain.yaml  # every camera, T_cn_cnm1\n"
      "  orthocal export rig.json --format mrcal -o models/  # models/<camera>.cameramodel\n"
      "  orthocal export rig.json --camera cam1 --format opencv -o cam1.yml  # one camera");
  return {sub, [a]() { return RunExport(*a); }};
}

}  // namespace orthocal::cli
