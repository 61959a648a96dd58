#pragma once
// Stage 3 of the aprilgrid detector: recovery of the tags the search missed. Each missing tag
// next to found ones is predicted from its neighbours, and accepted when the cells sampled at
// the prediction read its own code. Rounds repeat while tags are added, so the grid grows
// outward from what was found.

#include <functional>
#include <optional>

#include <opencv2/core/mat.hpp>

#include "apriltag_runner.h"
#include "board_frame.h"
#include "corner_refinement.h"

namespace orthocal::detect::internal {

struct RecoveryOptions {
  int max_code_mismatches = 8;  // cells allowed to disagree with the tag's code
};

// `gray`: the image as it came (for reading cells); `view8`: the 8-bit detection view. A tag is
// predicted with its found neighbours' homography, and where that reads too many cells wrong,
// with its corners refined on the image's edges from there (`refiner`, when given), then by
// libapriltag on the predicted region, enlarged and upsampled, and last with the smooth map of
// the neighbourhood (3 × 3 tags, then 5 × 5), which bends with a fisheye (read directly, then
// refined, then shifted by up to a cell and a half to where its cells read best). A tag any of
// whose cells the homography puts outside the image is never recovered. Returns the number of tags
// added.
int RecoverMissingTags(const BoardFrame& frame, const AprilTagRunner& apriltag, const cv::Mat& gray,
                       const cv::Mat& view8, double full_scale, const RecoveryOptions& options,
                       const CornerRefiner* refiner, TagSet* tags);

// How many of tag `id`'s code cells, sampled where `to_image` puts them, disagree with its code;
// nullopt when a cell falls outside the image or the samples have no contrast.
std::optional<int> CodeMismatches(const BoardFrame& frame, const cv::Mat& gray, double full_scale,
                                  int id,
                                  const std::function<Eigen::Vector2d(double, double)>& to_image);

}  // namespace orthocal::detect::internal
