#pragma once
// The neighbour checks of the aprilgrid detector: what the board's own regularity says about a
// detection. Only neighbours on the board and maps fitted to found corners are used, so the
// checks hold for any rotation of the board in the image, and for a board partly out of view.

#include <vector>

#include "board_frame.h"
#include "corner_refinement.h"
#include "orthocal/detect/board_detector.h"

namespace orthocal::detect::internal {

// Stage 2: a tag whose homography predicts none of its found neighbours' corners (within 0.6 of
// its size: generous, as a fisheye bends the grid one pitch away) is a mis-decode or a
// reflection, and is removed, when at least two neighbours were found to judge by. Returns the
// ids removed, with their reasons added to `rejections`.
std::vector<int> RejectInconsistentTags(const BoardFrame& frame, TagSet* tags,
                                        std::vector<TagRejection>* rejections);

// Stage 5: each corner against the smooth map of its tag's 3 × 3 neighbourhood (the neighbours'
// corners only). A corner farther from the prediction than max(0.35 px, 7 % of a cell, 4 × the
// map's own residual RMS, which is larger in a noisy image of small tags) locked onto the wrong
// structure: it is refined again from the prediction, and dropped when that fails
// too: a wrong corner costs a calibration far more than a missing one. A corner the refinement
// could not place (libapriltag's own) is held to the limit without the residual's term.
// A tag with too few neighbours for that map (at the board's corner, beside the frame's edge or
// a fisheye's image circle) is checked corner by corner against a map of its 5 × 5
// neighbourhood and its other three corners, weighted towards the corner; its unrefined corners
// are dropped, and a refined one that is not repaired is kept unless it is a tenth of the tag
// off. All maps come from the corners as they arrive. `refined` is updated for corners refined
// again; returns the corners dropped and counts the repaired ones.
CornerFlags CheckCornersAgainstNeighbours(const BoardFrame& frame, const CornerRefiner& refiner,
                                          TagSet* tags, CornerFlags* refined, int* repaired);

}  // namespace orthocal::detect::internal
