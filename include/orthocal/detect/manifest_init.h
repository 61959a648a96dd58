#pragma once
// A capture manifest made from a folder of images (`orthocal init`): which files are captures,
// flats and dark frames, their levels and their poses, each decision said in words so that the
// user can check it before calibrating.
//
//  * Files: the images (png, jpg, jpeg, tif, tiff, bmp, pgm, ppm, pnm) in and below the folders
//  given, and
//    the files given, sorted by name. A name matching the dark pattern is a dark frame (a flat at
//    level 0); one matching the flat pattern is a flat; the rest are captures. Patterns are shell
//    globs on the file name (default *dark*, *flat*).
//  * Levels (`levels`):
//      pattern  the first group of `level_regex` in the file name (default: a number after
//               "level", "flat", "lvl" or "l", e.g. level_0.25_1.png, flat_0.5.png);
//      exif     exposure time × ISO from each file's EXIF, relative to the brightest capture;
//      one      every capture at one level (no "level" written);
//      auto     pattern when it matches every capture and flat, else exif when every file has
//               both values, else one.
//  * Poses (`poses`):
//      one      every capture shows the board in one place (the paper's lattice);
//      multi    every capture is a view of its own ("poses": "multi");
//      pattern  the first group of `pose_regex` in the file name is the pose id;
//      detect   the board is detected in each capture: consecutive captures (by name) whose common
//               corners moved by at most `pose_tolerance_px` (median) share a pose;
//      auto     detect when there are two captures or more, else one.

#include <functional>
#include <string>
#include <vector>

namespace orthocal::detect {

struct InitOptions {
  std::string target;  // the target spec file
  std::string levels = "auto";
  std::string level_regex = R"((?:level|flat|lvl|l)[_-]?([0-9]+(?:\.[0-9]+)?))";
  std::string flat_glob = "*flat*";
  std::string dark_glob = "*dark*";
  std::string poses = "auto";
  std::string pose_regex;
  double pose_tolerance_px = 2.0;
};

struct InitResult {
  std::string manifest_json;           // the manifest's text
  std::vector<std::string> decisions;  // what was decided, one line each
  int captures = 0, flats = 0, poses = 0;
};

// `inputs`: folders, files or shell globs. `manifest_path`: where the manifest will be written
// (its paths are relative to its folder). Throws InputError for an input that names nothing, an
// unknown mode, a regex that does not parse, levels the pattern or EXIF cannot give every file,
// or a target spec that cannot be read.
InitResult InitManifest(const std::vector<std::string>& inputs, const std::string& manifest_path,
                        const InitOptions& options,
                        const std::function<void(int, int)>& progress = {});

}  // namespace orthocal::detect
