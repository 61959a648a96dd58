#pragma once
// Detection over a whole capture manifest: every capture on both cores (results in manifest
// order), and the intensity of every lattice point:
//
//  * with a flat at the capture's level: the flat's median over 5 × 5 pixels at the corner's
//    pixel, saturated and clipped pixels (0 or full scale) left out and counted;
//  * without one: no corner intensities; instead the target's white gaps (three points per gap)
//    are sampled in the capture itself, through the nearest found tag's homography. These
//    points are not on the corner lattice.
//
// Intensities are in the image's DN: 0..255 for 8-bit, 0..65535 for 16-bit.

#include <functional>
#include <optional>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "orthocal/detect/board_detector.h"
#include "orthocal/detect/capture_manifest.h"

namespace orthocal::detect {

struct WhiteSample {
  double board_x = 0, board_y = 0, pixel_x = 0, pixel_y = 0, intensity = 0;
};

struct CaptureDetection {
  std::string image;  // as named in the manifest
  double level = 1.0;
  std::string pose;    // the manifest's pose id ("" without poses); a rig's moment
  std::string camera;  // a rig's camera ("" for one camera's captures)
  int width = 0, height = 0, bit_depth = 8;
  ImageDetection detection;
  std::vector<int> missing_tags;
  std::string intensity_source;  // "flat", "white_gaps" or "none"
  int intensity_excluded = 0;    // saturated or clipped pixels left out
  std::vector<WhiteSample> white_samples;
  // The median of the capture's own white-gap samples (DN), with or without flats: what the
  // level check of calibrate compares (calib/capture_screening.h). None for chessboards.
  std::optional<double> white_level;
  std::string flat;  // the flat its intensities come from, as the manifest names it
};

struct ManifestDetection {
  std::string manifest;
  target::TargetSpec target;
  bool multi_pose = false;  // more than one pose (the manifest's pose ids, or "poses": "multi")
  std::vector<CaptureDetection> captures;
};

// A rig's detections: some capture names its camera.
bool IsRig(const ManifestDetection& detections);
// A rig's detections by camera, in order of each camera's first capture: each one camera's
// captures (their moments as pose ids, multi_pose when it has more than one).
std::vector<std::pair<std::string, ManifestDetection>> SplitByCamera(
    const ManifestDetection& detections);

// The detections without the captures of `poses` (held-out views, a rig's moments left out),
// multi_pose as the rest have it.
ManifestDetection WithoutPoses(const ManifestDetection& detections,
                               const std::set<std::string>& poses);

// The target's corners in one image, by the detector its type takes (tags, chessboard, ChArUco).
ImageDetection DetectTarget(const cv::Mat& image, const target::TargetSpec& target,
                            const DetectorOptions& options = {});

// The smallest capture side: 32 px.
constexpr int kMinCaptureSide = 32;

// Reads and detects every capture. Throws InputError naming the image for a missing or corrupt
// file, a capture smaller than kMinCaptureSide, captures of different sizes or bit depths, or a
// flat or dark frame whose size or bit depth differs from its capture. `progress(done, total)` may
// be empty.
ManifestDetection DetectManifest(const CaptureManifest& manifest,
                                 const DetectorOptions& options = {},
                                 const std::function<void(int, int)>& progress = {});

// The contract JSON (docs/formats.md): {"images": [{image, level, tags_detected, tags_rejected,
// corners: [{tag_id, corner, board_x, board_y, pixel_x, pixel_y, intensity?}]}…], …}.
std::string ToJson(const ManifestDetection& detections);

}  // namespace orthocal::detect
