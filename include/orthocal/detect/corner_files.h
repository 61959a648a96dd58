#pragma once
// Corners from elsewhere: detections that another detector (or orthocal detect, earlier) found,
// read into the same ManifestDetection that detecting a manifest gives, so that every method
// can be compared on like corners (docs/formats.md, "Corner files").
//
//  * orthocal's own detections JSON ("format": "orthocal-detections", written by
//    orthocal detect -o);
//  * a corners CSV with the columns image, board_x, board_y, board_z, pixel_x, pixel_y and,
//    optionally, level, pose, tag_id and corner (for chessboards, ChArUco boards and any other
//    detector's output); every image is one capture, and one pose unless a pose column groups
//    captures of several levels;
//  * mrcal's corners.vnl ("# filename x y level", the corners of each image row by row, "- -"
//    for an image without a board, level "-" for a missing corner), with the chessboard given
//    by a target spec (its cols × rows inner corners and square).
//
// Pixel coordinates are OpenCV's, (0,0) at the centre of the top-left pixel, as mrcal's are.
// Without a tag id, each distinct board point is a "tag" of its own (corner 0), as a
// chessboard's inner corners are.

#include <optional>
#include <string>

#include "orthocal/detect/manifest_detection.h"
#include "orthocal/target/target_spec.h"

namespace orthocal::detect {

enum class CornerFileKind { kNone, kDetectionsJson, kCornersCsv, kMrcalVnl };

// What a file is, by its name and (for .json) its "format": kNone for a capture manifest.
CornerFileKind CornerFileKindOf(const std::string& path);

struct CornerFileOptions {
  // The images' size; without it, it is read from the images where the file names them and
  // they exist (relative to the corner file's folder).
  std::optional<int> width, height;
  // The board: required for corners.vnl (a chessboard); recorded otherwise.
  std::optional<target::TargetSpec> target;
};

// Throws InputError naming the file, line and column for anything it cannot read: a missing
// column, a non-finite number, an image size it cannot find, a vnl image with the wrong number
// of corners for the target.
ManifestDetection LoadCornerFile(const std::string& path, const CornerFileOptions& options = {});

}  // namespace orthocal::detect
