#pragma once
// The capture manifest (design.md, contract):
//
//   { "target": "target.json",
//     "captures": [ {"image": "l025/0001.png", "level": 0.25}, … ],
//     "flats":    [ {"image": "flat_025.png", "level": 0.25}, {"image": "dark.png", "level": 0.0} ] }
//
// Paths are relative to the manifest's folder; `target` is a file or an inline spec. `level` may
// be omitted when every capture omits it (a single-level set); it is then 1.
//
// "poses": "multi" says that every capture shows the board in a pose of its own (the classical
// multi-view calibration set, for `orthocal compare`); the default, "single", is one pose for all.

#include <optional>
#include <string>
#include <vector>

#include "orthocal/target/target_spec.h"

namespace orthocal::detect {

struct ManifestImage {
  std::string name;  // as written in the manifest
  std::string path;  // resolved against the manifest's folder
  double level = 1.0;
};

struct CaptureManifest {
  std::string path;
  target::TargetSpec target;
  std::vector<ManifestImage> captures;
  std::vector<ManifestImage> flats;
  bool levels_given = true;
  bool multi_pose = false;
  // The flat at `level`, or nullptr.
  const ManifestImage* FlatAt(double level) const;
};

// Throws InputError naming the manifest and the field for malformed JSON, a missing target or
// capture list, non-finite or negative levels, or levels given for some captures but not others.
CaptureManifest LoadManifest(const std::string& path);

}  // namespace orthocal::detect
