#pragma once
// Finding an aprilgrid in an image: every tag, its id checked against the board and its
// neighbours, missing tags recovered from the lattice, and every corner refined to subpixel
// accuracy.
//
// Pipeline:
//  1. libapriltag 3.3 on an 8-bit view of the image (16-bit images are stretched between robust
//     percentiles for this step only), with the family widened for 2-bit borders.
//  2. Ids not on the board are rejected; so is a tag whose corners disagree with every detected
//     neighbour's prediction (a mis-decode, or a reflection of the grid).
//  3. Second pass: every missing tag next to found ones is predicted from the homography of its
//     found neighbours, and accepted when the cells sampled there match its own code.
//  4. Refinement: near each corner, points on the tag's two outer edges are located along their
//     normals (the mid-level crossing of the profile, with bilinear sampling) and a quadratic is
//     fitted to each edge, so that curved (distorted) edges meet where they really meet. On
//     Kalibr grids the corner squares' edges continue the tag's edges through the corner and are
//     used as well.
//
// Pixel convention: OpenCV's, (0,0) is the centre of the top-left pixel. libapriltag's native
// corners put (0,0) at the top-left pixel's corner; they are shifted by −0.5 px on the way in.

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "orthocal/target/board_geometry.h"

namespace orthocal::detect {

struct DetectorOptions {
  double quad_decimate = 1.0;  // libapriltag's; 1 keeps small tags
  bool refine = true;          // subpixel edge refinement (step 4)
  bool second_pass = true;     // recovery of missing tags (step 3)
  int max_code_mismatches = 8; // cells of a predicted tag allowed to disagree with its code
};

struct DetectedCorner {
  int tag_id = 0;
  int corner = 0;
  double board_x = 0, board_y = 0;
  double board_z = 0;               // 0 on a flat target (corners from elsewhere may say otherwise)
  double pixel_x = 0, pixel_y = 0;  // OpenCV convention
  bool refined = false;
  std::optional<double> intensity;  // DN, where sampled
  std::optional<double> dark_intensity;  // DN in the dark frame (a flat at level 0), where there is one
};

struct TagRejection {
  int tag_id = 0;
  std::string reason;
};

struct ImageDetection {
  int tags_detected = 0;   // accepted tags, recovered ones included
  int tags_recovered = 0;  // of those, found by the second pass
  int tags_rejected = 0;
  int corners_dropped = 0;  // of accepted tags, corners far from where their neighbours put them
  std::vector<int> tag_ids;  // accepted, ascending
  std::vector<TagRejection> rejections;
  std::vector<DetectedCorner> corners;  // by tag id, then corner 0..3; dropped ones left out
};

// One tag as libapriltag reports it, in its native convention (for comparisons with its own
// expected outputs).
struct RawTag {
  int id = 0;
  int hamming = 0;
  double corners[4][2];
};

class BoardDetector {
 public:
  BoardDetector(const target::BoardGeometry& board, DetectorOptions options = {});
  ~BoardDetector();
  BoardDetector(const BoardDetector&) = delete;
  BoardDetector& operator=(const BoardDetector&) = delete;

  // `image`: 8- or 16-bit, one channel. Safe to call from several threads at once.
  ImageDetection Detect(const cv::Mat& image) const;

  // libapriltag alone on an 8-bit image, with its own options.
  std::vector<RawTag> DetectRaw(const cv::Mat& gray8, double quad_decimate, bool refine_edges) const;

  const target::BoardGeometry& board() const { return board_; }

 private:
  struct Impl;
  target::BoardGeometry board_;
  DetectorOptions options_;
  std::unique_ptr<Impl> impl_;
};

// The intensity at a pixel of a flat: the median of the 5 × 5 pixels around it, leaving out
// saturated and clipped pixels (at 0 or full scale); nullopt when more than half are.
std::optional<double> SampleFlat(const cv::Mat& flat, double pixel_x, double pixel_y, int* excluded);

}  // namespace orthocal::detect
