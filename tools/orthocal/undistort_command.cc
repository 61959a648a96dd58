// orthocal undistort: geometric and photometric correction of images with a calibration.
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "cli_support.h"
#include "orthocal/core/error.h"
#include "orthocal/correct/camera_undistort.h"
#include "orthocal/correct/stereo_rectify.h"
#include "orthocal/correct/undistort.h"
#include "orthocal/detect/manifest_detection.h"
#include "orthocal/io/atomic_file.h"
#include "orthocal/io/image_io.h"
#include "orthocal/model/calibration_file.h"
#include "orthocal/plane/plane_file.h"

namespace orthocal::cli {
namespace {

namespace fs = std::filesystem;

struct UndistortArgs {
  std::string calibration;
  std::string camera;  // one camera of a rig
  std::vector<std::string> inputs;
  std::string output;
  std::string geometry = "camera";
  bool photometric = false;
  double level = -1;
  double scale = 0;
  double margin = 0;
  double fill = 0;
  bool float_output = false;
  double alpha = 0;
  std::string size;
  bool fill_uncovered = false;
  std::string mask;
  bool rectify = false;  // a rig's stereo pair
  std::string pair;      // its cameras "A,B"
  std::string target;    // the board to check a rectified pair on
};

// --size WxH, when given.
std::optional<cv::Size> ParseSize(const std::string& size) {
  if (size.empty()) return std::nullopt;
  int w = 0, h = 0;
  char x = 0, extra = 0;
  if (std::sscanf(size.c_str(), "%d%c%d%c", &w, &x, &h, &extra) != 3 || (x != 'x' && x != 'X') ||
      w < 4 || h < 4) {
    throw InputError("--size '" + size +
                     "': write the output size as WIDTHxHEIGHT, e.g. 1920x1080");
  }
  return cv::Size(w, h);
}

bool HasImageExtension(const fs::path& p) {
  const std::string e = p.extension().string();
  return e == ".png" || e == ".tif" || e == ".tiff" || e == ".jpg";
}

// The output paths: one file, or one per input in a folder.
std::vector<std::string> OutputPaths(const UndistortArgs& a, bool* single) {
  *single = a.inputs.size() == 1 && HasImageExtension(a.output);
  if (a.inputs.size() > 1 && HasImageExtension(a.output)) {
    throw InputError("-o " + a.output +
                     ": with several inputs, -o names a folder, not an image file");
  }
  if (*single && a.photometric && fs::path(a.output).extension() == ".jpg") {
    throw InputError("-o " + a.output +
                     ": photometric output is 16-bit PNG or 32-bit float TIFF, not JPEG");
  }
  std::error_code ec;
  if (!*single && fs::path(a.output).has_extension() && !fs::is_directory(a.output, ec)) {
    throw InputError(
        "-o " + a.output + ": '" + fs::path(a.output).extension().string() +
        "' is not an image format orthocal writes; give a .png, .tif or .jpg file, or a folder");
  }
  if (!*single) io::CheckOutputFolder(a.output, "-o");
  std::vector<std::string> outputs;
  std::map<std::string, std::string>
      source_of;  // output → input, to refuse two inputs writing one output
  for (const std::string& in : a.inputs) {
    const std::string ext =
        a.photometric ? (a.float_output ? ".tif" : ".png") : fs::path(in).extension().string();
    outputs.push_back(
        *single ? a.output
                : (fs::path(a.output) / (fs::path(in).stem().string() + "_undistorted" + ext))
                      .string());
    io::CheckOutputFile(outputs.back(), "-o");
    io::CheckNotAnInput(outputs.back(), in);
    io::CheckNotAnInput(outputs.back(), a.calibration);
    const auto [it, fresh] = source_of.emplace(outputs.back(), in);
    if (!fresh) {
      throw InputError(in + ": its output " + outputs.back() + " is also " + it->second +
                       "'s; inputs with the same file name need separate runs or renaming");
    }
  }
  for (const std::string& in : a.inputs) {
    if (source_of.count(in))
      throw InputError(in +
                       ": this input would be overwritten by another's output; choose another -o");
  }
  return outputs;
}

// A photometric result in the output's format: 16-bit PNG with 65535 the top calibrated level
// (docs/formats.md), or 32-bit float TIFF; nothing to do for geometry alone.
void WritePhotometric(const UndistortArgs& a, const std::string& output, double top, cv::Mat* out) {
  if (!a.photometric) return;
  const std::string ext = fs::path(output).extension().string();
  if (ext == ".png") {
    out->convertTo(*out, CV_16U, 65535.0 / top);
  } else if (ext != ".tif" && ext != ".tiff") {
    throw InputError("-o " + output +
                     ": photometric output is .png (16-bit) or .tif (32-bit float)");
  }
}

// Reads, corrects and writes every input (progress on a terminal), with either undistorter.
// Returns the number of images written.
template <class Undistorter>
int CorrectEach(const UndistortArgs& a, const std::vector<std::string>& outputs, double top,
                const Undistorter& undistorter, double intensity_min, double intensity_max) {
  const bool tty = isatty(fileno(stderr));
  int written = 0;
  for (size_t i = 0; i < a.inputs.size(); ++i) {
    if (tty && a.inputs.size() > 1)
      std::fprintf(stderr, "\rorthocal undistort: image %zu of %zu", i + 1, a.inputs.size());
    const cv::Mat image = io::ReadImage(a.inputs[i]);
    correct::ApplyReport report;
    cv::Mat out;
    try {
      out = undistorter.Apply(image, &report);
    } catch (const InputError& e) {
      throw InputError(a.inputs[i] + ": " + e.what());
    }
    WritePhotometric(a, outputs[i], top, &out);
    io::WriteImageAtomically(outputs[i], out);
    ++written;
    if (!tty || a.inputs.size() == 1)
      std::printf("wrote %s (%dx%d)\n", outputs[i].c_str(), out.cols, out.rows);
    if (report.outside_intensity > 0) {
      std::printf(
          "  %d pixels had an intensity outside the calibrated range [%.1f, %.1f] DN (+-5 %%): set "
          "to %g\n",
          report.outside_intensity, intensity_min, intensity_max, a.fill);
    }
  }
  if (tty && a.inputs.size() > 1) std::fprintf(stderr, "\n");
  return written;
}

// A camera model (many views): a pinhole image over the whole frame.
int RunCameraUndistort(const UndistortArgs& a, const model::CameraModel& model) {
  if (a.geometry != "camera") {
    throw InputError("--geometry " + a.geometry +
                     ": a camera model (many views) undistorts to a pinhole image; "
                     "plane and none need the plane model of one board pose");
  }
  if (a.margin != 0)
    throw InputError(
        "--margin is for a plane model; a camera model's domain is its views' hulls (see "
        "--fill-uncovered)");
  correct::CameraUndistortOptions options;
  if (!(a.alpha >= 0 && a.alpha <= 1))
    throw InputError("--alpha " + std::to_string(a.alpha) + ": choose a value between 0 and 1");
  options.alpha = a.alpha;
  if (a.level >= 0) options.level = a.level;
  options.fill = a.fill;
  options.fill_uncovered = a.fill_uncovered;
  options.photometric = a.photometric;
  options.size = ParseSize(a.size);
  bool single = false;
  const std::vector<std::string> outputs = OutputPaths(a, &single);
  if (!a.mask.empty()) {
    for (const std::string& in : a.inputs) io::CheckNotAnInput(a.mask, in);
    io::CheckNotAnInput(a.mask, a.calibration);
    io::CheckOutputFile(a.mask, "--mask");
  }
  const auto t0 = std::chrono::steady_clock::now();
  const correct::CameraUndistorter undistorter(model, options);
  const double build_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  CorrectEach(a, outputs, model.levels.back(), undistorter,
              model.photometry ? model.photometry->intensity_min : 0.0,
              model.photometry ? model.photometry->intensity_max : 0.0);
  if (!a.mask.empty()) {
    io::WriteImageAtomically(a.mask, undistorter.covered());
    std::printf(
        "wrote %s (255 where the views cover the ray, 0 where the lens model extrapolates or the "
        "frame ends)\n",
        a.mask.c_str());
  }
  const Eigen::Matrix3d& k = undistorter.camera_matrix();
  const int total = undistorter.output_size().area();
  std::printf(
      "orthocal undistort: %zu image(s) to a pinhole camera %dx%d, alpha %g%s; maps built once in "
      "%.0f ms\n",
      a.inputs.size(), undistorter.output_size().width, undistorter.output_size().height, a.alpha,
      a.photometric ? " + photometric (level units, over the frame)" : "", build_ms);
  std::printf("  new camera matrix: fx %.4f fy %.4f cx %.4f cy %.4f\n", k(0, 0), k(1, 1), k(0, 2),
              k(1, 2));
  if (undistorter.outside_frame() > 0) {
    std::printf("  %d of %d output pixels (%.1f %%) see past the source frame: set to %g\n",
                undistorter.outside_frame(), total, 100.0 * undistorter.outside_frame() / total,
                a.fill);
  }
  if (undistorter.uncovered() > 0) {
    std::printf(
        "  %d of %d output pixels (%.1f %%) lie beyond the views' corners, where the lens model "
        "extrapolates: %s\n",
        undistorter.uncovered(), total, 100.0 * undistorter.uncovered() / total,
        a.fill_uncovered ? "set to the fill"
                         : "kept (--fill-uncovered blanks them, --mask writes where they are)");
  }
  if (!single) std::printf("wrote into %s\n", a.output.c_str());
  return kExitOk;
}

// The board's corners in two images, matched by tag and corner.
void SharedCorners(const cv::Mat& left, const cv::Mat& right, const target::TargetSpec& target,
                   std::vector<Eigen::Vector2d>* a, std::vector<Eigen::Vector2d>* b) {
  const detect::ImageDetection da = detect::DetectTarget(left, target);
  const detect::ImageDetection db = detect::DetectTarget(right, target);
  std::map<std::pair<int, int>, Eigen::Vector2d> in_b;
  for (const detect::DetectedCorner& k : db.corners)
    in_b[{k.tag_id, k.corner}] = Eigen::Vector2d(k.pixel_x, k.pixel_y);
  for (const detect::DetectedCorner& k : da.corners) {
    const auto it = in_b.find({k.tag_id, k.corner});
    if (it == in_b.end()) continue;
    a->emplace_back(k.pixel_x, k.pixel_y);
    b->push_back(it->second);
  }
}

// --rectify: a rig's stereo pair, rectified with orthocal's own models, and the epipolar check
// on the board's corners where the images show it.
int RunRectify(const UndistortArgs& a, const model::RigModel& rig) {
  if (a.photometric || a.geometry != "camera" || a.alpha != 0 || !a.mask.empty() || a.margin != 0)
    throw InputError(
        "--rectify takes --pair, --size, --fill and --fill-uncovered; leave out --photometric, "
        "--geometry, --alpha, --margin and --mask");
  if (a.inputs.size() % 2 != 0) {
    throw InputError("--rectify takes the images in pairs (left right left right …); " +
                     std::to_string(a.inputs.size()) + " were given");
  }
  const auto [left, right] = StereoPairOf(rig, a.pair, a.calibration);
  const correct::PairRectification r = correct::RectifyPair(rig, left, right, ParseSize(a.size));
  io::CheckOutputFolder(a.output, "-o");
  std::vector<std::string> outputs;
  for (size_t i = 0; i < a.inputs.size(); ++i) {
    const std::string& id = rig.cameras[i % 2 == 0 ? left : right].id;
    outputs.push_back((fs::path(a.output) / id /
                       (fs::path(a.inputs[i]).stem().string() + "_rectified" +
                        fs::path(a.inputs[i]).extension().string()))
                          .string());
    for (const std::string& in : a.inputs) io::CheckNotAnInput(outputs.back(), in);
    io::CheckNotAnInput(outputs.back(), a.calibration);
  }
  std::vector<std::unique_ptr<correct::CameraUndistorter>> undistorters;
  for (int side = 0; side < 2; ++side) {
    correct::CameraUndistortOptions o;
    o.camera_matrix = r.k;
    o.rotation = side == 0 ? r.rect_from_a : r.rect_from_b;
    o.size = r.size;
    o.fill = a.fill;
    o.fill_uncovered = a.fill_uncovered;
    undistorters.push_back(std::make_unique<correct::CameraUndistorter>(
        rig.cameras[side == 0 ? left : right].model, o));
  }
  // The board to check the pair on: --target, else the calibration's own (none for corners
  // from a file without a board spec).
  std::optional<target::TargetSpec> target;
  if (!a.target.empty()) {
    target = target::LoadTargetSpec(a.target);
  } else {
    const target::TargetSpec own = target::ParseTargetSpec(
        rig.cameras[left].model.target_json.empty() ? "{\"type\": \"points\"}"
                                                    : rig.cameras[left].model.target_json,
        a.calibration + ": the target");
    if (own.type != "points") target = own;
  }
  std::printf(
      "orthocal undistort --rectify: %s (left) and %s (right), baseline %.6f %s; both rectified "
      "%dx%d with fx = fy %.4f, cx %.4f, cy %.4f\n",
      rig.cameras[left].id.c_str(), rig.cameras[right].id.c_str(), r.baseline,
      rig.cameras[left].model.board_units.c_str(), r.size.width, r.size.height, r.k(0, 0),
      r.k(0, 2), r.k(1, 2));
  std::vector<Eigen::Vector2d> corners_a, corners_b;
  for (size_t p = 0; p < a.inputs.size() / 2; ++p) {
    cv::Mat images[2];
    for (int side = 0; side < 2; ++side) {
      const size_t i = 2 * p + static_cast<size_t>(side);
      images[side] = io::ReadImage(a.inputs[i]);
      cv::Mat out;
      try {
        out = undistorters[static_cast<size_t>(side)]->Apply(images[side]);
      } catch (const InputError& e) {
        throw InputError(a.inputs[i] + ": " + e.what());
      }
      fs::create_directories(fs::path(outputs[i]).parent_path());
      io::WriteImageAtomically(outputs[i], out);
      std::printf("wrote %s\n", outputs[i].c_str());
    }
    cv::Mat gray[2];
    for (int side = 0; side < 2; ++side) {
      gray[side] = images[side];
      if (gray[side].channels() == 3) cv::cvtColor(gray[side], gray[side], cv::COLOR_BGR2GRAY);
    }
    if (target) SharedCorners(gray[0], gray[1], *target, &corners_a, &corners_b);
  }
  const correct::EpipolarCheck check = correct::CheckEpipolar(rig, r, corners_a, corners_b);
  if (!target) {
    std::printf(
        "  epipolar check: not made: %s was calibrated from corners without a board spec; give "
        "the board with --target to check the pair on it\n",
        a.calibration.c_str());
  } else if (check.points == 0) {
    std::printf(
        "  epipolar check: no board corner was found in both images of a pair; give pairs that "
        "show the board to check the rectification\n");
  } else {
    std::printf(
        "  epipolar check: %d board corners seen in both images, rectified from their detected "
        "pixels: vertical disparity %.4f px RMS, %.4f px median (of its size), %.4f px max, "
        "%+.4f px mean (the two detections' errors are in it)%s\n",
        check.points, check.rms, check.median, check.max, check.mean,
        check.uncovered > 0
            ? ("; " + std::to_string(check.uncovered) +
               " more lie outside a camera's covered frame, where its model extrapolates, and are "
               "not counted")
                  .c_str()
            : "");
  }
  return kExitOk;
}

int RunUndistort(const UndistortArgs& a) {
  const model::CalibrationFile file = LoadCalibrationFor(a.calibration, a.camera, a.rectify);
  if (file.kind() == model::ModelKind::kRig) return RunRectify(a, file.rig());
  if (!a.pair.empty() || !a.target.empty())
    throw InputError("--pair and --target are for --rectify with a rig's calibration");
  if (a.rectify) {
    throw InputError("--rectify: " + a.calibration +
                     " is one camera's calibration; rectifying needs a rig's (calibrate captures "
                     "that name their cameras)");
  }
  if (file.kind() == model::ModelKind::kCamera) return RunCameraUndistort(a, file.camera());
  if (a.alpha != 0 || !a.size.empty() || a.fill_uncovered || !a.mask.empty()) {
    throw InputError(
        "--alpha, --size, --fill-uncovered and --mask are for a camera model (many views); " +
        a.calibration + " is the plane model of one board pose");
  }
  correct::UndistortOptions options;
  if (a.geometry == "camera")
    options.geometry = correct::Geometry::kCamera;
  else if (a.geometry == "plane")
    options.geometry = correct::Geometry::kPlane;
  else if (a.geometry == "none")
    options.geometry = correct::Geometry::kNone;
  else
    throw InputError("--geometry '" + a.geometry + "': choose camera, plane or none");
  if (options.geometry == correct::Geometry::kNone && !a.photometric) {
    throw InputError(
        "--geometry none without --photometric would change nothing; add --photometric");
  }
  options.photometric = a.photometric;
  if (a.level >= 0) options.level = a.level;
  options.plane_scale = a.scale;
  options.margin = a.margin;
  options.fill = a.fill;
  if (!std::isfinite(a.fill)) throw InputError("--fill must be a finite number");
  if (!(a.margin >= 0 && a.margin <= 1))
    throw InputError("--margin must be between 0 and 1 (a fraction of the corners' box)");
  if (!(a.scale >= 0) || !std::isfinite(a.scale))
    throw InputError("--scale must be a positive number of px per board unit");
  if (!std::isfinite(a.level)) throw InputError("--level must be a finite level");
  const model::PlaneModel& model = file.plane();
  // One output file, or a folder for many.
  bool single = false;
  const std::vector<std::string> outputs = OutputPaths(a, &single);
  const auto t0 = std::chrono::steady_clock::now();
  const correct::Undistorter undistorter(model, options);
  const double build_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  const int written = CorrectEach(a, outputs, model.levels.back(), undistorter, model.intensity_min,
                                  model.intensity_max);
  const int total = undistorter.output_size().area();
  std::printf("orthocal undistort: %d image(s), %s geometry%s; maps built once in %.0f ms\n",
              written, a.geometry.c_str(), a.photometric ? " + photometric (level units)" : "",
              build_ms);
  if (options.geometry == correct::Geometry::kPlane) {
    std::printf("  orthophoto %dx%d at %.6g px per %s\n", undistorter.output_size().width,
                undistorter.output_size().height, undistorter.plane_scale(),
                model.board_units.c_str());
  }
  if (undistorter.outside_domain() > 0) {
    std::printf(
        "  %d of %d output pixels (%.1f %%) lie outside the calibrated board area: set to %g "
        "(--margin widens it)\n",
        undistorter.outside_domain(), total, 100.0 * undistorter.outside_domain() / total, a.fill);
  }
  if (a.photometric) {
    std::printf("  photometric scale: %s\n", a.float_output
                                                 ? "32-bit float TIFF, the value is the level"
                                                 : "16-bit PNG, 65535 = the top calibrated level");
  }
  if (!single) std::printf("wrote into %s\n", a.output.c_str());
  return kExitOk;
}

}  // namespace

Command AddUndistortCommand(CLI::App& app) {
  auto a = std::make_shared<UndistortArgs>();
  CLI::App* sub = app.add_subcommand(
      "undistort",
      "Correct images with a calibration: geometry into the camera frame (straight lines "
      "straight), an "
      "orthophoto of the board plane, or none; and optionally photometry (intensity -> true "
      "relative radiance). "
      "A camera model (many views) gives a pinhole image over the whole frame (--alpha).");
  sub->add_option("calibration", a->calibration, "calib.json from orthocal calibrate")->required();
  AddCameraOption(sub, &a->camera);
  sub->add_option("inputs", a->inputs, "Images to correct (8/16-bit, gray or colour)")->required();
  sub->add_option("-o,--output", a->output, "Output image (one input) or folder")->required();
  sub->add_option("--geometry", a->geometry, "camera, plane or none")->capture_default_str();
  sub->add_flag("--photometric", a->photometric,
                "Also convert intensities to true relative radiance (level units) through the "
                "inverse's level component");
  sub->add_option("--level", a->level,
                  "Level at which to evaluate the geometry (default: the top calibrated level)")
      ->check(NumberIn(0, 1e6));
  sub->add_option(
         "--scale", a->scale,
         "Orthophoto scale for --geometry plane, px per board unit (default: about the image's)")
      ->check(NumberIn(0, 1e9));
  sub->add_option("--margin", a->margin,
                  "Treat this fraction of the corners' box beyond it as calibrated (default 0: no "
                  "extrapolation)")
      ->capture_default_str()
      ->check(NumberIn(0, 1));
  sub->add_option("--fill", a->fill, "Value of pixels outside the calibrated domain")
      ->capture_default_str()
      ->check(NumberIn(-1e30, 1e30));
  sub->add_flag("--float", a->float_output,
                "Photometric output as 32-bit float TIFF (default: 16-bit PNG)");
  sub->add_option("--alpha", a->alpha,
                  "Camera model: 0 keeps only pixels that see the frame (no black border), 1 keeps "
                  "every source pixel; "
                  "as OpenCV's getOptimalNewCameraMatrix")
      ->capture_default_str();
  sub->add_option("--size", a->size,
                  "Camera model: the output size WxH (default: the calibration's)");
  sub->add_flag("--fill-uncovered", a->fill_uncovered,
                "Camera model: also set pixels beyond the views' corners (where the lens model "
                "extrapolates) to --fill");
  sub->add_option("--mask", a->mask,
                  "Camera model: write the coverage mask here (PNG, 255 = covered)");
  sub->add_flag("--rectify", a->rectify,
                "A rig: rectify stereo pairs (the inputs as left right left right ...) with "
                "orthocal's own lens models into -o/<camera>/, and check the board's corners' "
                "vertical disparity");
  sub->add_option("--pair", a->pair,
                  "--rectify on a rig of more than two cameras: the pair A,B (left, right)");
  sub->add_option("--target", a->target,
                  "--rectify: the board (a target spec) whose corners check the rectified pair "
                  "(default: the calibration's own)");
  sub->footer(
      "Examples:\n"
      "  orthocal undistort calib.json frame.png -o frame_undistorted.png\n"
      "  orthocal undistort calib.json captures/*.png --photometric --float -o corrected/\n"
      "  orthocal undistort rig.json --rectify cam0/0001.png cam1/0001.png -o rectified/");
  return {sub, [a]() { return RunUndistort(*a); }};
}

}  // namespace orthocal::cli
