#pragma once
// compare on a rig (docs/comparison.md, "A rig"): K-fold by moment. Each method is fitted on the
// other folds' moments; at a held-out moment each camera that saw the board gives its pose from
// that camera's own corners, and the rig's extrinsics carry it into every other camera that saw
// the moment, where its corners are scored. Private to the compare module.

#include <functional>
#include <string>

#include "orthocal/compare/comparison.h"
#include "orthocal/detect/manifest_detection.h"

namespace orthocal::compare {

// Adds the rows of orthocal's rig and OpenCV's stereoCalibrate (5-coefficient and rational
// models, each camera first calibrated alone by FitCamera, then the pair refined together with
// CALIB_USE_INTRINSIC_GUESS) to `out`. Throws InputError for fewer than two cameras or folds
// outside [2, moments].
void CompareRig(const detect::ManifestDetection& detections, const CompareOptions& options,
                Comparison* out, const std::function<void(const std::string&)>& say);

}  // namespace orthocal::compare
