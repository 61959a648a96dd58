// orthocal undistort: geometric and photometric correction of images with a calibration.
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "cli_support.h"
#include "orthocal/calib/calibration_file.h"
#include "orthocal/core/error.h"
#include "orthocal/correct/undistort.h"
#include "orthocal/io/atomic_file.h"
#include "orthocal/io/image_io.h"

namespace orthocal::cli {
namespace {

namespace fs = std::filesystem;

struct UndistortArgs {
  std::string calibration;
  std::vector<std::string> inputs;
  std::string output;
  std::string geometry = "camera";
  bool photometric = false;
  double level = -1;
  double scale = 0;
  double margin = 0;
  double fill = 0;
  bool float_output = false;
};

bool HasImageExtension(const fs::path& p) {
  const std::string e = p.extension().string();
  return e == ".png" || e == ".tif" || e == ".tiff" || e == ".jpg";
}

int RunUndistort(const UndistortArgs& a) {
  correct::UndistortOptions options;
  if (a.geometry == "camera") options.geometry = correct::Geometry::kCamera;
  else if (a.geometry == "plane") options.geometry = correct::Geometry::kPlane;
  else if (a.geometry == "none") options.geometry = correct::Geometry::kNone;
  else throw InputError("--geometry '" + a.geometry + "': choose camera, plane or none");
  if (options.geometry == correct::Geometry::kNone && !a.photometric) {
    throw InputError("--geometry none without --photometric would change nothing; add --photometric");
  }
  options.photometric = a.photometric;
  if (a.level >= 0) options.level = a.level;
  options.plane_scale = a.scale;
  options.margin = a.margin;
  options.fill = a.fill;
  if (!std::isfinite(a.fill)) throw InputError("--fill must be a finite number");
  if (!(a.margin >= 0 && a.margin <= 1)) throw InputError("--margin must be between 0 and 1 (a fraction of the corners' box)");
  if (!(a.scale >= 0) || !std::isfinite(a.scale)) throw InputError("--scale must be a positive number of px per board unit");
  if (!std::isfinite(a.level)) throw InputError("--level must be a finite level");
  const calib::CalibrationModel model = calib::LoadCalibration(a.calibration);
  // One output file, or a folder for many.
  const bool single = a.inputs.size() == 1 && HasImageExtension(a.output);
  if (a.inputs.size() > 1 && HasImageExtension(a.output)) {
    throw InputError("-o " + a.output + ": with several inputs, -o names a folder, not an image file");
  }
  if (single && a.photometric && fs::path(a.output).extension() == ".jpg") {
    throw InputError("-o " + a.output + ": photometric output is 16-bit PNG or 32-bit float TIFF, not JPEG");
  }
  std::vector<std::string> outputs;
  for (const std::string& in : a.inputs) {
    const std::string ext = a.photometric ? (a.float_output ? ".tif" : ".png") : fs::path(in).extension().string();
    outputs.push_back(single ? a.output : (fs::path(a.output) / (fs::path(in).stem().string() + "_undistorted" + ext)).string());
    io::CheckNotAnInput(outputs.back(), in);
    io::CheckNotAnInput(outputs.back(), a.calibration);
  }
  const auto t0 = std::chrono::steady_clock::now();
  const correct::Undistorter undistorter(model, options);
  const double build_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  const bool tty = isatty(fileno(stderr));
  const double top = model.levels.back();
  int written = 0;
  for (size_t i = 0; i < a.inputs.size(); ++i) {
    if (tty && a.inputs.size() > 1) std::fprintf(stderr, "\rorthocal undistort: image %zu of %zu", i + 1, a.inputs.size());
    const cv::Mat image = io::ReadImage(a.inputs[i]);
    correct::ApplyReport report;
    cv::Mat out;
    try {
      out = undistorter.Apply(image, &report);
    } catch (const InputError& e) {
      throw InputError(a.inputs[i] + ": " + e.what());
    }
    if (a.photometric) {
      const std::string ext = fs::path(outputs[i]).extension().string();
      if (ext == ".png") {
        // 16-bit: 65535 is the top calibrated level (documented in docs/formats.md).
        out.convertTo(out, CV_16U, 65535.0 / top);
      } else if (ext != ".tif" && ext != ".tiff") {
        throw InputError("-o " + outputs[i] + ": photometric output is .png (16-bit) or .tif (32-bit float)");
      }
    }
    io::WriteImageAtomically(outputs[i], out);
    ++written;
    if (!tty || a.inputs.size() == 1) {
      std::printf("wrote %s (%dx%d)\n", outputs[i].c_str(), out.cols, out.rows);
    }
    if (report.outside_intensity > 0) {
      std::printf("  %d pixels had an intensity outside the calibrated range [%.1f, %.1f] DN (+-5 %%): set to %g\n",
                  report.outside_intensity, model.intensity_min, model.intensity_max, a.fill);
    }
  }
  if (tty && a.inputs.size() > 1) std::fprintf(stderr, "\n");
  const int total = undistorter.output_size().area();
  std::printf("orthocal undistort: %d image(s), %s geometry%s; maps built once in %.0f ms\n", written,
              a.geometry.c_str(), a.photometric ? " + photometric (level units)" : "", build_ms);
  if (options.geometry == correct::Geometry::kPlane) {
    std::printf("  orthophoto %dx%d at %.6g px per %s\n", undistorter.output_size().width,
                undistorter.output_size().height, undistorter.plane_scale(), model.board_units.c_str());
  }
  if (undistorter.outside_domain() > 0) {
    std::printf("  %d of %d output pixels (%.1f %%) lie outside the calibrated board area: set to %g (--margin widens it)\n",
                undistorter.outside_domain(), total, 100.0 * undistorter.outside_domain() / total, a.fill);
  }
  if (a.photometric) {
    std::printf("  photometric scale: %s\n",
                a.float_output ? "32-bit float TIFF, the value is the level" : "16-bit PNG, 65535 = the top calibrated level");
  }
  if (!single) std::printf("wrote into %s\n", a.output.c_str());
  return kExitOk;
}

}  // namespace

Command AddUndistortCommand(CLI::App& app) {
  auto a = std::make_shared<UndistortArgs>();
  CLI::App* sub = app.add_subcommand(
      "undistort",
      "Correct images with a calibration: geometry into the camera frame (straight lines straight), an "
      "orthophoto of the board plane, or none; and optionally photometry (intensity -> true relative radiance).");
  sub->add_option("calibration", a->calibration, "calib.json from orthocal calibrate")->required();
  sub->add_option("inputs", a->inputs, "Images to correct (8/16-bit, gray or colour)")->required();
  sub->add_option("-o,--output", a->output, "Output image (one input) or folder")->required();
  sub->add_option("--geometry", a->geometry, "camera, plane or none")->capture_default_str();
  sub->add_flag("--photometric", a->photometric,
                "Also convert intensities to true relative radiance (level units) through the inverse's level component");
  sub->add_option("--level", a->level, "Level at which to evaluate the geometry (default: the top calibrated level)");
  sub->add_option("--scale", a->scale, "Orthophoto scale for --geometry plane, px per board unit (default: about the image's)");
  sub->add_option("--margin", a->margin,
                  "Treat this fraction of the corners' box beyond it as calibrated (default 0: no extrapolation)")
      ->capture_default_str();
  sub->add_option("--fill", a->fill, "Value of pixels outside the calibrated domain")->capture_default_str();
  sub->add_flag("--float", a->float_output, "Photometric output as 32-bit float TIFF (default: 16-bit PNG)");
  return {sub, [a]() { return RunUndistort(*a); }};
}

}  // namespace orthocal::cli
