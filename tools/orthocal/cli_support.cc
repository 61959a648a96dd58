#include "cli_support.h"

#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <iostream>

#include <opencv2/core/utils/logger.hpp>

#include "orthocal/core/error.h"
#include "orthocal/core/text_file.h"
#include "orthocal/detect/capture_manifest.h"
#include "orthocal/detect/corner_files.h"
#include "orthocal/io/atomic_file.h"
#include "orthocal/json/json_input.h"
#include "orthocal/model/camera_model.h"
#include "orthocal/report/calibration_report.h"
#include "orthocal/target/target_spec.h"

namespace orthocal::cli {

// --degrees for a camera model: "auto", or "D[+rR][,L]": the total degree D over u, radial terms
// up to degree R beyond it, and the degree L in level.
void ParseCameraDegrees(const std::string& text, camera::CameraCalibrationOptions* o) {
  if (text == "auto") return;
  const std::string usage =
      "--degrees '" + text +
      "': for many views give the lens's total degree D, optionally +rR (radial "
      "terms up to degree R) and ,L (its degree in level), e.g. 5, 3+r7 or 5,1; or 'auto'";
  int d = 0, r = -1, l = -1;
  size_t at = 0;
  auto number = [&](int* out) {
    size_t used = 0;
    try {
      *out = std::stoi(text.substr(at), &used);
    } catch (const std::exception&) {
      throw InputError(usage);
    }
    at += used;
  };
  number(&d);
  if (text.compare(at, 2, "+r") == 0) {
    at += 2;
    number(&r);
  }
  if (at < text.size() && text[at] == ',') {
    ++at;
    number(&l);
  }
  if (at != text.size()) throw InputError(usage);
  if (d < 1 || d > 20 || (r >= 0 && (r < d || r > 21)) || l > 4)
    throw InputError(usage + " (D 1..20, R from D to 21, L 0..4)");
  o->degree = d;
  if (r >= 0) o->radial_degree = r;
  if (l >= 0) o->level_degree = l;
}

void ParseCameraOptions(const std::string& degrees, const std::string& core,
                        camera::CameraCalibrationOptions* o) {
  ParseCameraDegrees(degrees, o);
  if (core != "auto") {
    const auto c = model::CoreFromName(core);
    if (!c)
      throw InputError("--core '" + core + "': give auto, pinhole, equidistant or stereographic");
    o->core = *c;
  }
}

namespace {

std::string Bound(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}

}  // namespace

CLI::Validator NumberIn(double lo, double hi) {
  return CLI::Validator(
      [lo, hi](std::string& text) -> std::string {
        const std::optional<double> parsed = ParseDecimal(text);
        if (!parsed) return "'" + text + "' is not a finite decimal number";
        const double v = *parsed;
        if (v < lo || v > hi)
          return "'" + text + "' is outside [" + Bound(lo) + ", " + Bound(hi) + "]";
        return "";
      },
      "in [" + Bound(lo) + ", " + Bound(hi) + "]", "NUMBER");
}

CLI::Validator IntegerIn(long long lo, long long hi) {
  return CLI::Validator(
      [lo, hi](std::string& text) -> std::string {
        char* end = nullptr;
        errno = 0;
        const long long v = std::strtoll(text.c_str(), &end, 10);
        if (text.empty() || end != text.c_str() + text.size() || errno == ERANGE) {
          return "'" + text + "' is not a whole number";
        }
        if (v < lo || v > hi)
          return "'" + text + "' is outside " + std::to_string(lo) + ".." + std::to_string(hi);
        return "";
      },
      std::to_string(lo) + ".." + std::to_string(hi), "INTEGER");
}

model::CalibrationFile LoadCalibrationFor(const std::string& path, const std::string& camera,
                                          bool rig_ok) {
  model::CalibrationFile f = model::LoadCalibration(path, camera, "--camera");
  if (f.kind() == model::ModelKind::kRig && !rig_ok) {
    throw InputError(path + " is a rig of the cameras " + f.rig().Ids() +
                     "; choose one with --camera " + f.rig().cameras.front().id);
  }
  return f;
}

std::pair<size_t, size_t> StereoPairOf(const model::RigModel& rig, const std::string& pair,
                                       const std::string& calibration) {
  auto index = [&](const std::string& id) {
    return static_cast<size_t>(&rig.Find(id, "--pair") - rig.cameras.data());
  };
  if (!pair.empty()) {
    const size_t comma = pair.find(',');
    if (comma == std::string::npos)
      throw InputError("--pair " + pair + ": give two camera ids, e.g. --pair " + rig.Ids());
    const size_t first = index(pair.substr(0, comma)), second = index(pair.substr(comma + 1));
    if (first == second) throw InputError("--pair " + pair + ": give two different cameras");
    return {first, second};
  }
  if (rig.cameras.size() != 2) {
    throw InputError(calibration + " is a rig of " + std::to_string(rig.cameras.size()) +
                     " cameras (" + rig.Ids() + "); choose the stereo pair with --pair A,B");
  }
  const size_t ref = static_cast<size_t>(rig.reference);
  return {ref, 1 - ref};
}

void AddCameraOption(CLI::App* app, std::string* camera) {
  app->add_option("--camera", *camera,
                  "A rig's calib.json: the camera (its id) whose model to use");
}

void AddInputOptions(CLI::App* app, InputOptions* options) {
  app->add_option("--image-size", options->image_size,
                  "For a corner file: the images' size WxH (default: read from the images it "
                  "names, beside it)");
  app->add_option("--target", options->target,
                  "For a corner file: the target spec (required for mrcal's corners.vnl, a "
                  "chessboard; recorded otherwise)");
}

detect::ManifestDetection ReadDetections(const std::string& input, const InputOptions& options,
                                         const std::string& command,
                                         detect::CaptureManifest* manifest) {
  if (detect::CornerFileKindOf(input) != detect::CornerFileKind::kNone) {
    detect::CornerFileOptions o;
    if (!options.image_size.empty()) {
      int w = 0, h = 0;
      char x = 0, extra = 0;
      if (std::sscanf(options.image_size.c_str(), "%d%c%d%c", &w, &x, &h, &extra) != 3 ||
          (x != 'x' && x != 'X') || w < 1 || h < 1 || w > 100000 || h > 100000) {
        throw InputError("--image-size '" + options.image_size +
                         "': give the width and height in pixels as WxH, e.g. 752x480");
      }
      o.width = w;
      o.height = h;
    }
    if (!options.target.empty()) o.target = target::LoadTargetSpec(options.target);
    if (manifest) *manifest = detect::CaptureManifest();
    return detect::LoadCornerFile(input, o);
  }
  if (!options.image_size.empty() || !options.target.empty()) {
    throw InputError(input +
                     ": --image-size and --target are for corner files; a manifest names its "
                     "images and its target");
  }
  const detect::CaptureManifest m = detect::LoadManifest(input);
  const bool tty = isatty(fileno(stderr));
  detect::ManifestDetection d = detect::DetectManifest(m, {}, [&](int done, int total) {
    if (tty)
      std::fprintf(stderr, "\rorthocal %s: detecting, image %d of %d", command.c_str(), done,
                   total);
  });
  if (tty) std::fprintf(stderr, "\n");
  if (manifest) *manifest = m;
  return d;
}

std::string OneLine(const std::string& text) {
  size_t end = text.size();
  while (end > 0 && std::isspace(static_cast<unsigned char>(text[end - 1]))) --end;
  std::string out;
  for (size_t i = 0; i < end;) {
    const unsigned char c = static_cast<unsigned char>(text[i]);
    // The length of a valid UTF-8 sequence starting here, or 0.
    size_t n = c < 0x80 ? 1 : (c >> 5) == 0x6 ? 2 : (c >> 4) == 0xe ? 3 : (c >> 3) == 0x1e ? 4 : 0;
    for (size_t k = 1; k < n; ++k) {
      if (i + k >= end || (static_cast<unsigned char>(text[i + k]) >> 6) != 0x2) n = 0;
    }
    if (c == '\n') {
      out += "\\n";
    } else if (c == '\t') {
      out += "\\t";
    } else if (n == 0 || c < 0x20 || c == 0x7f) {
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\x%02x", c);
      out += buf;
      n = 1;
    } else {
      out.append(text, i, n);
    }
    i += n;
  }
  return out;
}

int RunMain(int argc, char** argv) {
  // OpenCV's own log lines (codec warnings) would break the one-line messages.
  cv::utils::logging::setLogLevel(cv::utils::logging::LOG_LEVEL_SILENT);
  CLI::App app{
      "orthocal: calibrate a camera as a coordinate-and-brightness measuring device with "
      "polynomials orthonormal on the calibration lattice.",
      "orthocal"};
  app.require_subcommand(1);
  app.set_version_flag("--version", "orthocal 0.1.0");
  std::vector<Command> commands;
  commands.push_back(AddPaperCommand(app));
  commands.push_back(AddTargetCommand(app));
  commands.push_back(AddSimulateCommand(app));
  commands.push_back(AddDetectCommand(app));
  commands.push_back(AddCalibrateCommand(app));
  commands.push_back(AddUndistortCommand(app));
  commands.push_back(AddMapCommand(app));
  commands.push_back(AddCompareCommand(app));
  commands.push_back(AddExportCommand(app));
  commands.push_back(AddInitCommand(app));

  // A mistyped command would reach CLI11 as a stray argument ("A subcommand is required").
  if (argc > 1 && argv[1][0] != '-') {
    const std::string name = argv[1];
    std::vector<std::string> names;
    for (const Command& c : commands) names.push_back(c.app->get_name());
    if (std::find(names.begin(), names.end(), name) == names.end()) {
      const std::string near = json::Nearest(name, names);
      std::string list;
      for (const std::string& n : names) list += (list.empty() ? "" : ", ") + n;
      std::cerr << "orthocal: unknown command '" << OneLine(name) << "'"
                << (near.empty() ? "" : "; did you mean '" + near + "'?") << " (commands: " << list
                << "); run 'orthocal --help' for usage\n";
      return kExitBadInput;
    }
  }
  {
    std::string line = "orthocal";
    for (int i = 1; i < argc; ++i) {
      const std::string a = argv[i];
      const bool plain = !a.empty() && a.find_first_of(" \t'\"\\$`") == std::string::npos;
      line += " " + (plain ? a : "'" + a + "'");
    }
    report::SetCommandLine(line);
  }
  // "-o -" (any output flag given "-"): the output goes to standard output, and what the command
  // says about it to standard error, so that a pipe gets the data alone.
  for (int i = 2; i < argc; ++i) {
    const std::string arg = argv[i], previous = argv[i - 1];
    const bool dash_value = (arg == "-" && previous.size() > 1 && previous[0] == '-' &&
                             previous.find('=') == std::string::npos) ||
                            (arg.size() > 2 && arg.compare(0, 2, "--") == 0 && arg.size() >= 2 &&
                             arg.compare(arg.size() - 2, 2, "=-") == 0);
    if (dash_value) {
      std::fflush(stdout);
      const int data = dup(STDOUT_FILENO);
      if (data >= 0 && dup2(STDERR_FILENO, STDOUT_FILENO) >= 0) io::SetStandardOutput(data);
      break;
    }
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::string where = "orthocal";
    for (const CLI::App* sub : app.get_subcommands()) where += " " + sub->get_name();
    std::cerr << where << ": " << OneLine(e.what()) << "; run '" << where << " --help' for usage\n";
    return kExitBadInput;
  }
  for (const Command& command : commands) {
    if (!command.app->parsed()) continue;
    const std::string where = "orthocal " + command.app->get_name() + ": ";
    int code = kExitFailure;
    try {
      // Every output of the run is staged, and put in place only when the whole run succeeded.
      io::OutputBatch outputs;
      code = command.run();
      // What was printed must have reached its reader (a full disk behind > file) before the
      // outputs go in place.
      if (std::fflush(stdout) != 0 || std::ferror(stdout)) {
        std::cerr << where << "cannot write to standard output (" << std::strerror(errno)
                  << "); nothing was written\n";
        return kExitFailure;
      }
      if (code == kExitOk) outputs.Commit();
    } catch (const InputError& e) {
      std::cerr << where << OneLine(e.what()) << "\n";
      return kExitBadInput;
    } catch (const NumericalFailure& e) {
      // An estimate the library could not turn into advice: a runtime failure, not bad input.
      std::cerr << where << "numerical failure: " << OneLine(e.what()) << "\n";
      return kExitFailure;
    } catch (const std::bad_alloc&) {
      std::cerr << where << "out of memory; use smaller or fewer images\n";
      return kExitFailure;
    } catch (const std::exception& e) {
      std::cerr << where << "internal error: " << OneLine(e.what()) << "\n";
      return kExitFailure;
    }
    return code;
  }
  return kExitBadInput;  // unreachable: require_subcommand(1)
}

}  // namespace orthocal::cli
