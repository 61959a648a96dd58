#include "cli_support.h"

#include <unistd.h>

#include <cstdio>
#include <exception>
#include <iostream>

#include "orthocal/core/error.h"
#include "orthocal/model/camera_model.h"
#include "orthocal/detect/capture_manifest.h"
#include "orthocal/detect/corner_files.h"
#include "orthocal/target/target_spec.h"

namespace orthocal::cli {

// --degrees for a camera model: "auto", or "D[+rR][,L]": the total degree D over u, radial terms
// up to degree R beyond it, and the degree L in level.
void ParseCameraDegrees(const std::string& text, camera::CameraCalibrationOptions* o) {
  if (text == "auto") return;
  const std::string usage = "--degrees '" + text + "': for many views give the lens's total degree D, optionally +rR (radial "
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
  if (d < 1 || d > 20 || (r >= 0 && (r < d || r > 21)) || l > 4) throw InputError(usage + " (D 1..20, R from D to 21, L 0..4)");
  o->degree = d;
  if (r >= 0) o->radial_degree = r;
  if (l >= 0) o->level_degree = l;
}

void ParseCameraOptions(const std::string& degrees, const std::string& core, camera::CameraCalibrationOptions* o) {
  ParseCameraDegrees(degrees, o);
  if (core != "auto") {
    const auto c = model::CoreFromName(core);
    if (!c) throw InputError("--core '" + core + "': give auto, pinhole, equidistant or stereographic");
    o->core = *c;
  }
}

void AddInputOptions(CLI::App* app, InputOptions* options) {
  app->add_option("--image-size", options->image_size,
                  "For a corner file: the images' size WxH (default: read from the images it names, beside it)");
  app->add_option("--target", options->target,
                  "For a corner file: the target spec (required for mrcal's corners.vnl, a chessboard; recorded otherwise)");
}

detect::ManifestDetection ReadDetections(const std::string& input, const InputOptions& options, const std::string& command,
                                         detect::CaptureManifest* manifest) {
  if (detect::CornerFileKindOf(input) != detect::CornerFileKind::kNone) {
    detect::CornerFileOptions o;
    if (!options.image_size.empty()) {
      int w = 0, h = 0;
      char x = 0, extra = 0;
      if (std::sscanf(options.image_size.c_str(), "%d%c%d%c", &w, &x, &h, &extra) != 3 || (x != 'x' && x != 'X') || w < 1 ||
          h < 1 || w > 100000 || h > 100000) {
        throw InputError("--image-size '" + options.image_size + "': give the width and height in pixels as WxH, e.g. 752x480");
      }
      o.width = w;
      o.height = h;
    }
    if (!options.target.empty()) o.target = target::LoadTargetSpec(options.target);
    if (manifest) *manifest = detect::CaptureManifest();
    return detect::LoadCornerFile(input, o);
  }
  if (!options.image_size.empty() || !options.target.empty()) {
    throw InputError(input + ": --image-size and --target are for corner files; a manifest names its images and its target");
  }
  const detect::CaptureManifest m = detect::LoadManifest(input);
  const bool tty = isatty(fileno(stderr));
  detect::ManifestDetection d = detect::DetectManifest(m, {}, [&](int done, int total) {
    if (tty) std::fprintf(stderr, "\rorthocal %s: detecting, image %d of %d", command.c_str(), done, total);
  });
  if (tty) std::fprintf(stderr, "\n");
  if (manifest) *manifest = m;
  return d;
}

int RunMain(int argc, char** argv) {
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
    std::cerr << where << ": " << e.what() << "; run '" << where << " --help' for usage\n";
    return kExitBadInput;
  }
  for (const Command& command : commands) {
    if (!command.app->parsed()) continue;
    try {
      return command.run();
    } catch (const InputError& e) {
      std::cerr << "orthocal " << command.app->get_name() << ": " << e.what() << "\n";
      return kExitBadInput;
    } catch (const std::exception& e) {
      std::cerr << "orthocal " << command.app->get_name() << ": internal error: " << e.what()
                << "\n";
      return kExitFailure;
    }
  }
  return kExitBadInput;  // unreachable: require_subcommand(1)
}

}  // namespace orthocal::cli
