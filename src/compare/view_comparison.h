#pragma once
// compare on a multi-view set (docs/comparison.md): K-fold by view; each held-out view's pose
// fitted from half of its corners with the intrinsics fixed and scored on the other half, and the
// other way round. Private to the classical module.

#include <functional>
#include <string>

#include <nlohmann/json.hpp>

#include "orthocal/compare/comparison.h"
#include "orthocal/detect/manifest_detection.h"

namespace orthocal::compare {

// Debian's python3 with mrcal (python3-mrcal) and OpenCV's bindings (python3-opencv), or "".
std::string MrcalPython();
// src/compare/mrcal_baseline.py on `in` with that python: its JSON output, or {"error": …}.
nlohmann::json RunMrcalJson(const std::string& python, const nlohmann::json& in);

// Adds the geometry rows of orthocal, ceres-joint and OpenCV's four models to `out`. Throws
// InputError for folds outside [2, views].
void CompareViews(const detect::ManifestDetection& detections, const CompareOptions& options,
                  Comparison* out, const std::function<void(const std::string&)>& say);

}  // namespace orthocal::compare
