// orthocal init: a capture manifest from a folder of images, with every decision printed.
#include <unistd.h>

#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "cli_support.h"
#include "orthocal/detect/manifest_init.h"
#include "orthocal/io/atomic_file.h"

namespace orthocal::cli {
namespace {

struct InitArgs {
  std::vector<std::string> inputs;
  std::string output;
  detect::InitOptions options;
};

int RunInit(const InitArgs& a) {
  io::CheckOutputFile(a.output, "-o");
  for (const std::string& in : a.inputs) io::CheckNotAnInput(a.output, in);
  const bool tty = isatty(fileno(stderr));
  const detect::InitResult r =
      detect::InitManifest(a.inputs, a.output, a.options, [&](int done, int total) {
        if (tty)
          std::fprintf(stderr, "\rorthocal init: detecting the board %d/%d%s", done, total,
                       done == total ? "\n" : "");
      });
  io::WriteFileAtomically(a.output, r.manifest_json);
  std::printf("orthocal init: %d captures, %d flats and dark frames, %d pose(s)\n", r.captures,
              r.flats, r.poses);
  for (const std::string& d : r.decisions) std::printf("  %s\n", d.c_str());
  std::printf("wrote %s; check it, then: orthocal calibrate %s -o calib.json\n",
              io::Shown(a.output).c_str(), a.output == "-" ? "manifest.json" : a.output.c_str());
  return kExitOk;
}

}  // namespace

Command AddInitCommand(CLI::App& app) {
  auto a = std::make_shared<InitArgs>();
  CLI::App* sub = app.add_subcommand("init",
                                     "Write a capture manifest for a folder of images: captures, "
                                     "flats (names matching --flats) and dark frames "
                                     "(--dark), their levels (from the file names, the EXIF "
                                     "exposure time x ISO, or one level) and their poses "
                                     "(by detecting the board, by a name pattern, one, or one per "
                                     "capture). Prints what it decided.");
  sub->add_option("inputs", a->inputs,
                  "Folders, image files or quoted shell patterns ('shots/*.jpg')")
      ->required();
  sub->add_option("-t,--target", a->options.target,
                  "The target spec file (orthocal target writes one)")
      ->required();
  sub->add_option("-o,--output", a->output, "The manifest to write ('-' for standard output)")
      ->required();
  sub->add_option("--levels", a->options.levels, "auto, pattern, exif or one")
      ->capture_default_str();
  sub->add_option("--level-regex", a->options.level_regex,
                  "Its first group is the level in a file name")
      ->capture_default_str();
  sub->add_option("--flats", a->options.flat_glob, "File names of flats (a shell glob)")
      ->capture_default_str();
  sub->add_option("--dark", a->options.dark_glob, "File names of dark frames (level 0)")
      ->capture_default_str();
  sub->add_option("--poses", a->options.poses,
                  "auto (detect for 2+ captures), one, multi, pattern or detect")
      ->capture_default_str();
  sub->add_option("--pose-regex", a->options.pose_regex,
                  "With --poses pattern: its first group is the pose id");
  sub->add_option("--pose-tolerance", a->options.pose_tolerance_px,
                  "With detect: consecutive captures whose corners moved by at most this (median, "
                  "px) share a pose")
      ->capture_default_str()
      ->check(NumberIn(1e-6, 1e6));
  sub->footer(
      "Examples:\n"
      "  orthocal init testdata/demo -t target.json -o manifest.json\n"
      "  orthocal init 'shots/*.jpg' -t target.json --levels exif -o manifest.json\n"
      "  orthocal init views/ -t target.json --poses multi -o manifest.json");
  return {sub, [a]() { return RunInit(*a); }};
}

}  // namespace orthocal::cli
