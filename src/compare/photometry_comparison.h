#pragma once
// compare's photometry on a single pose (docs/comparison.md): leave one level out; orthocal's
// level inverse against flat-field division and OpenCV's response curves. Private to the
// classical module.

#include <functional>
#include <string>
#include <vector>

#include "orthocal/compare/comparison.h"
#include "orthocal/detect/capture_manifest.h"
#include "orthocal/detect/corner_observations.h"
#include "orthocal/detect/manifest_detection.h"
#include "orthocal/plane/calibration.h"

namespace orthocal::compare {

// The number of terms of a fitted component's polynomial.
inline int Terms(const plane::FittedComponent& c) {
  return static_cast<int>(c.fit.orthonormal_coefficients().rows());
}

// Adds the photometry rows (orthocal, flat-field, Debevec, Robertson) to `out`, and fills its
// held-out levels; or a note saying why they are skipped.
void ComparePhotometry(const detect::CaptureManifest& manifest,
                       const detect::ManifestDetection& detections, const CompareOptions& options,
                       const std::vector<detect::CornerObservation>& obs, Comparison* out,
                       const std::function<void(const std::string&)>& say);

}  // namespace orthocal::compare
