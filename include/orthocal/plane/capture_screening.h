#pragma once
// Screening a single-pose capture set before the fit (calibrate does it first): captures that
// cannot belong to the set are excluded with the reason, or, where the data cannot say which
// capture is wrong, the set is refused with the reason. Nothing passes silently.
//
//  * Pose: every capture of one pose shows each corner at the same pixel. A capture whose corners
//    lie, by their median, more than max(1 px, 6 × the captures' median) from the per-corner
//    median of all captures was taken from another pose: excluded. With two captures, or when
//    half or more disagree, the set is refused.
//  * Level: a capture's white gaps (its median white-gap intensity) must read like the other
//    captures at its level (within 5 %), and no darker than those at a lower level nor brighter
//    than those at a higher one. A capture that breaks this alone is excluded ("is its level
//    right?"); where two captures could each be the wrong one, the set is refused.
//  * Saturated flats: a flat whose samples at the corners are more than 5 % at full scale (or 0)
//    is saturated, and its values below full scale are no measurements either: its level is left
//    out of the intensity fit (the captures keep their geometry).
//  * Flats: with flats, every capture's level needs one (else the brightness would silently come
//    from the white gaps for all): refused.
//  * Coverage: tags that no capture shows are named (the maps there are interpolated).

#include <string>
#include <vector>

#include "orthocal/detect/manifest_detection.h"

namespace orthocal::plane {

struct ExcludedCapture {
  std::string image;
  std::string reason;
};

struct Screening {
  detect::ManifestDetection kept;         // the set to calibrate
  std::vector<ExcludedCapture> excluded;  // whole captures left out
  std::vector<std::string> notes;         // what else was left out or is worth knowing
};

// Throws InputError, with the reason, where the set cannot be screened into a consistent one.
Screening ScreenCaptures(const detect::ManifestDetection& detections);

// The thresholds above.
constexpr double kMinPoseShiftPx = 1.0;
constexpr double kPoseShiftOverMedian = 6.0;
constexpr double kLevelBrightnessTolerance = 0.05;
constexpr double kMaxFlatClippedFraction = 0.05;

}  // namespace orthocal::plane
