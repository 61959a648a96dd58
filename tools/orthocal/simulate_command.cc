// orthocal simulate: renders a synthetic capture set with exact ground truth.
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <memory>
#include <optional>
#include <string>

#include "cli_support.h"
#include "orthocal/core/error.h"
#include "orthocal/io/atomic_file.h"
#include "orthocal/sim/scene.h"
#include "orthocal/sim/simulate.h"

namespace orthocal::cli {
namespace {

struct SimulateArgs {
  std::string scene;
  std::string output;
  std::optional<std::uint64_t> seed;
  std::optional<double> corners;
  bool no_images = false;
};

int RunSimulate(const SimulateArgs& a) {
  io::CheckOutputFolder(a.output, "-o");
  sim::Scene scene = sim::LoadScene(a.scene);
  if (a.seed) scene.seed = *a.seed;
  if (a.corners && (!(*a.corners >= 0) || !std::isfinite(*a.corners))) {
    throw InputError("--corners must be a noise in px >= 0, e.g. 0.03");
  }
  if (a.no_images && !a.corners)
    throw InputError("--no-images writes only the corners; give --corners SIGMA too");
  if (a.corners) {
    const std::string path = sim::SimulateCorners(scene, a.output, *a.corners);
    std::printf(
        "orthocal simulate: the truth's corners with %g px noise in %s\n"
        "  calibrate them with: orthocal calibrate %s --image-size %dx%d -o calib.json\n",
        *a.corners, path.c_str(), path.c_str(), scene.camera.width, scene.camera.height);
    if (a.no_images) return kExitOk;
  }
  const bool tty = isatty(fileno(stderr));
  const sim::SimulationOutput out = sim::Simulate(scene, a.output, [&](int done, int total) {
    if (tty) std::fprintf(stderr, "\rorthocal simulate: image %d of %d", done, total);
  });
  if (tty) std::fprintf(stderr, "\n");
  if (scene.type == "paper_sensor") {
    std::printf(
        "orthocal simulate: paper sensor (18), %d lattice points x %d cycles, sigma %g\n"
        "  %s/observations.csv\n  %s\n",
        out.points, scene.paper_cycles, scene.paper_sigma, a.output.c_str(), out.truth.c_str());
    return kExitOk;
  }
  std::printf(
      "orthocal simulate: %d captures and %d flats (%d x %d, %d-bit) in %s\n"
      "  manifest: %s\n  truth:    %s (%d lattice points)\n",
      out.captures, out.flats, scene.camera.width, scene.camera.height, scene.bit_depth,
      a.output.c_str(), out.manifest.c_str(), out.truth.c_str(), out.points);
  return kExitOk;
}

}  // namespace

Command AddSimulateCommand(CLI::App& app) {
  auto a = std::make_shared<SimulateArgs>();
  CLI::App* sub = app.add_subcommand(
      "simulate",
      "Render a synthetic capture set from a scene file (docs/scene-format.md): the images, "
      "manifest.json and truth.json with the exact pixel and intensity of every lattice point.");
  sub->add_option("scene", a->scene, "Scene file (.json)")->required();
  sub->add_option("-o,--output", a->output, "Output folder (created if missing)")->required();
  sub->add_option("--seed", a->seed, "Noise seed, overriding the scene's")
      ->check(IntegerIn(0, 1LL << 62));
  sub->add_option("--corners", a->corners,
                  "Also write corners.csv: the truth's corners with Gaussian noise of this many px "
                  "(for calibrating apart "
                  "from the detector)");
  sub->add_flag("--no-images", a->no_images,
                "With --corners: write only corners.csv, render nothing");
  sub->footer(
      "Examples:\n"
      "  orthocal simulate testdata/demo/scene.json -o sim/          # captures, flats, "
      "manifest.json, truth.json\n"
      "  orthocal simulate testdata/scenes/wide_brown_30.json -o wide/ --corners 0.03 --no-images");
  return {sub, [a]() { return RunSimulate(*a); }};
}

}  // namespace orthocal::cli
