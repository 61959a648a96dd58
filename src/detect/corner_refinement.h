#pragma once
// Stage 4 of the aprilgrid detector: every corner refined to subpixel accuracy on the original
// intensities.
//
// Near each corner, the two edges of the tag that leave it are fitted to the pixels themselves.
// Each pixel on an edge's ramp gives the probit of the black fraction it sees, which is linear in
// its distance across the edge (a blurred step); the edge is the curve that makes it so, fitted
// by weighted least squares over every ramp pixel along the edge at once. No interpolation of
// the image is involved, so the result does not depend on where the edge falls within a pixel.
// The corner is where the two edge curves meet.
//
// Under blur and a nonlinear response every edge appears shifted towards its white side by the
// same δ. Where an edge is seen with both polarities (a Kalibr corner square continuing it, or
// the border's inner edge where a white cell follows), δ is fitted with it; other edges take the
// tag's median shift. Without corner squares the corner is extrapolated over most of the tag's
// side, and the lens bends it: the last pass takes each edge's curvature, and the band of pixels
// it fits, from the smooth map of the tag's 3 × 3 neighbourhood.

#include <optional>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "board_frame.h"

namespace orthocal::detect::internal {

class CornerRefiner {
 public:
  // `gray`: the image, 8- or 16-bit (or float), as it came; `full_scale`: 255 or 65535.
  CornerRefiner(const BoardFrame& frame, const cv::Mat& gray, double full_scale);

  // Corner k of `tag`, started where `h` (the tag's homography) puts it, or where `bend` does.
  // `delta`: the shift to correct edges seen with one polarity by; `deltas` collects the shifts
  // measured on edges seen with both. nullopt where the tag is too small (a cell under 1.2 px),
  // too few ramp pixels were found, or the refined corner moved implausibly far.
  std::optional<Eigen::Vector2d> Refine(const FoundTag& tag, const cv::Matx33d& h, int k,
                                        std::optional<double> delta, std::vector<double>* deltas,
                                        const LocalMap* bend) const;

 private:
  const BoardFrame& frame_;
  const cv::Mat& gray_;
  double full_scale_;
};

// Three passes over all tags: from libapriltag's corners (a corner that fails is tried again
// from where the neighbours' homography puts it: libapriltag sometimes puts a quad's corner on a
// corner square's far corner), from the refined ones with each tag's δ, and with the
// neighbourhood's smooth map. Returns which corners were refined; the others keep their place.
CornerFlags RefineAllCorners(const BoardFrame& frame, const CornerRefiner& refiner, TagSet* tags);

}  // namespace orthocal::detect::internal
