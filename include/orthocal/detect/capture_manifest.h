#pragma once
// The capture manifest (docs/formats.md, "Capture manifest", contract):
//
//   { "target": "target.json",
//     "captures": [ {"image": "l025/0001.png", "level": 0.25}, … ],
//     "flats":    [ {"image": "flat_025.png", "level": 0.25}, {"image": "dark.png", "level": 0.0} ]
//     }
//
// Paths are relative to the manifest's folder; `target` is a file or an inline spec. `level` may
// be omitted when every capture omits it (a single-level set); it is then 1.
//
// Poses. Without "pose" fields every capture shares one board pose (the plane calibration). A
// capture may carry "pose": <id> (a string or an integer): captures with the same id share a
// pose (the paper's lattice at several levels, seen from one place), different ids are different
// views of the board, and calibrate then fits a camera model. "poses": "multi" means one pose
// per capture (its id is the capture's image name). A flat may carry "pose" too; a flat without
// one serves every pose.
//
// Rigs. A capture may carry "camera": <id> (a non-empty string), every capture or none: the
// cameras of a rig. Its moments are the pose ids, shared by the captures the cameras took
// together; with "poses": "multi" a capture's moment is its image's file name without folder and
// extension (cam0/0001.png and cam1/0001.png are one moment). A flat may name its camera too; a
// flat serves only captures of the camera it names (none: of no camera).

#include <optional>
#include <string>
#include <vector>

#include "orthocal/target/target_spec.h"

namespace orthocal::detect {

struct ManifestImage {
  std::string name;  // as written in the manifest
  std::string path;  // resolved against the manifest's folder
  double level = 1.0;
  std::string pose;    // the pose id; empty: the manifest has no poses (one pose for all)
  std::string camera;  // the rig's camera; empty: the manifest is one camera's
};

struct CaptureManifest {
  std::string path;
  target::TargetSpec target;
  std::vector<ManifestImage> captures;
  std::vector<ManifestImage> flats;
  bool levels_given = true;
  // More than one pose: a multi-view set ("pose" ids or "poses": "multi").
  bool multi_pose = false;
  // The flat at `level` for captures of `pose` by `camera`: one of that camera and pose, else one
  // of that camera without a pose, else nullptr.
  const ManifestImage* FlatAt(double level, const std::string& pose = "",
                              const std::string& camera = "") const;
  // The distinct pose ids of the captures, in order of first appearance ({""} without poses).
  std::vector<std::string> PoseIds() const;
};

// Throws InputError naming the manifest and the field for malformed JSON, a missing target or
// capture list, non-finite or negative levels, levels or poses given for some captures but not
// others, a pose id that is neither a string nor an integer, "poses": "multi" together with
// pose ids, a camera given for some captures only, a rig without moments, or one camera with two
// captures of one moment at one level.
CaptureManifest LoadManifest(const std::string& path);

}  // namespace orthocal::detect
