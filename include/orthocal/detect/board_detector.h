#pragma once
// Finding an aprilgrid in an image: every tag, its id checked against the board and its
// neighbours, missing tags recovered from the lattice, and every corner refined to subpixel
// accuracy. Any rotation of the board in the image, steep tilts, fisheye edges and boards cut by
// the frame's edge are handled alike: no stage assumes which way the rows run or that the whole
// board is in view.
//
// Stages (each in its own file in src/detect/, with its own tests in tests/detect/):
//  1. Tag search (tag_search.h): libapriltag 3.3 at decimation 1, 2 and 3 on an 8-bit view of
//     the image (16-bit images are stretched between robust percentiles for this step only), the
//     family widened for 2-bit borders; ids not on the board, and ids found twice, rejected.
//  2. Neighbour check (neighbour_check.h): a tag whose corners disagree with every found
//     neighbour's is a mis-decode or a reflection of the grid, and is rejected.
//  3. Recovery (tag_recovery.h): every missing tag next to found ones is predicted from its
//     neighbours (their homography, else their smooth map, which bends with a fisheye, else
//     libapriltag on the predicted region), and accepted when its cells read its own code. The
//     grid grows outward round by round; a tag partly outside the image is never recovered.
//  4. Corner refinement (corner_refinement.h): the two edges at each corner fitted to the ramp
//     pixels themselves (a probit-linear blurred-edge model, δ for the response), in three
//     passes, the last with each edge's curvature from the neighbourhood's smooth map.
//  5. Corner check (neighbour_check.h): each corner against the smooth map of its neighbours'
//     corners; one far off is refined again from the prediction ("repaired"), or dropped.
// What they share, the board's geometry and the maps from board to image, is board_frame.h.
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
  double quad_decimate = 1.0;   // libapriltag's; 1 keeps small tags
  bool refine = true;           // subpixel refinement and the corner check (stages 4 and 5)
  bool second_pass = true;      // recovery of missing tags (stage 3)
  int max_code_mismatches = 8;  // cells of a predicted tag allowed to disagree with its code
};

struct DetectedCorner {
  int tag_id = 0;
  int corner = 0;
  double board_x = 0, board_y = 0;
  double board_z = 0;               // 0 on a flat target (corners from elsewhere may say otherwise)
  double pixel_x = 0, pixel_y = 0;  // OpenCV convention
  bool refined = false;
  std::optional<double> intensity;  // DN, where sampled
  std::optional<double>
      dark_intensity;  // DN in the dark frame (a flat at level 0), where there is one
};

struct TagRejection {
  int tag_id = 0;
  std::string reason;
};

struct ImageDetection {
  int tags_detected = 0;   // accepted tags, recovered ones included
  int tags_recovered = 0;  // of those, found by the recovery stage
  int tags_rejected = 0;
  int corners_refined = 0;   // of the corners kept, refined to subpixel accuracy
  int corners_repaired = 0;  // of those, refined again from where their neighbours put them
  int corners_dropped = 0;   // of accepted tags, corners far from where their neighbours put them
  std::vector<int> tag_ids;  // accepted, ascending
  std::vector<TagRejection> rejections;
  std::vector<DetectedCorner> corners;  // by tag id, then corner 0..3; dropped ones left out
  // Empty, or why these corners cannot give a pose: fewer than 2 tags, or every tag in one row
  // or column of the board (collinear).
  std::string pose_warning;
};

// The pose warning for a set of detected tags (see ImageDetection::pose_warning).
std::string PoseWarning(const target::BoardGeometry& board, const std::vector<int>& tag_ids);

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
  std::vector<RawTag> DetectRaw(const cv::Mat& gray8, double quad_decimate,
                                bool refine_edges) const;

  const target::BoardGeometry& board() const { return board_; }

 private:
  struct Impl;
  target::BoardGeometry board_;
  DetectorOptions options_;
  std::unique_ptr<Impl> impl_;
};

// A flat's window: (2 kFlatWindowHalf + 1)² pixels, 15 × 15. A flat is smooth (vignetting), so
// the window can be wide: on an 8-bit sensor with shot noise its mean is 3 times steadier than
// a 5 × 5 median.
constexpr int kFlatWindowHalf = 7;
constexpr int kFlatWindowPixels = (2 * kFlatWindowHalf + 1) * (2 * kFlatWindowHalf + 1);

// The intensity at a pixel of a flat (or a dark frame): the mean of the middle 80 % of the
// window's pixels around it, leaving out saturated and clipped pixels (at 0 or full scale,
// counted in *excluded); nullopt when more than half are.
std::optional<double> SampleFlat(const cv::Mat& flat, double pixel_x, double pixel_y,
                                 int* excluded);

// The median of the 5 × 5 pixels around a pixel of a capture, clipped ones left out as in
// SampleFlat: a white gap of the target, which a flat's window would overreach.
std::optional<double> SampleWindowMedian(const cv::Mat& image, double pixel_x, double pixel_y,
                                         int* excluded);

}  // namespace orthocal::detect
