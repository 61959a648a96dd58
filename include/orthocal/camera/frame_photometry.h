#pragma once
// The camera's photometry over the whole frame, from the flats of every view of a camera
// calibration (model::FramePhotometry).
//
// Each view's flats (the board lit white, one per level) are sampled on a grid inside the view's
// corner hull, where the board is certain to be, as the 5 × 5 median at each point (saturated or
// clipped pixels left out). Every view puts its board somewhere else, so together they reach
// the frame the views cover, not one footprint. The samples (pixel_x, pixel_y, intensity) →
// level are fitted with FitScattered, in the basis orthonormal on them, in one of two
// structures: joint, every term up to total degree d in the pixel and degree k in the intensity
// (k up to the number of levels less 2, at most 3: the samples of a pixel lie at the captured
// levels only, and a polynomial through all of them swings between them); or separable, a
// response in log intensity times a vignetting over the frame (photometry_physics.h), which two
// levels determine. The degrees are chosen by two-fold cross-validation by view (even views
// against odd ones) on the relative level error, d from 2, 4, 6, 8; the separable structure
// unless the joint one's own error is lower by 2 %, and then stored as the joint polynomial it
// stands for. The intensity polynomial (pixel_x, pixel_y, level) → intensity is fitted beside
// it, as the start of Newton on the level polynomial. The printed level error is the model's
// own: held out by view, the samples' scatter taken out (model::FramePhotometry::LevelError).

#include <functional>
#include <optional>
#include <string>

#include "orthocal/camera/camera_calibration.h"
#include "orthocal/detect/capture_manifest.h"
#include "orthocal/detect/manifest_detection.h"
#include "orthocal/model/camera_model.h"

namespace orthocal::camera {

struct FramePhotometryOptions {
  int step = 16;            // px between samples in a flat
  int max_samples = 60000;  // the step grows until the samples are at most this many
  std::optional<int> pixel_degree, intensity_degree;  // nullopt: by cross-validation
};

// A view without flats gives the target's white gaps instead, as detection sampled them in its
// captures (`detections`, when given): three points per gap, at each capture's level.
//
// nullopt, with the reason in `why`, when neither flats nor white gaps of the model's views reach
// two positive levels. Throws InputError for a flat that cannot be read or whose size differs
// from the model's.
std::optional<model::FramePhotometry> FitFramePhotometry(
    const detect::CaptureManifest& manifest, const model::CameraModel& model,
    const FramePhotometryOptions& options = {}, std::string* why = nullptr,
    const detect::ManifestDetection* detections = nullptr);

// The photometry step of the camera calibration, after CalibrateCamera: FitFramePhotometry on
// the manifest's flats, or the views' white gaps, into c->model.photometry, and into
// c->photometry_note why there is none. A manifest without a path (a corners file) has no
// intensities. Throws as FitFramePhotometry does.
void AddFramePhotometry(const detect::CaptureManifest& manifest,
                        const detect::ManifestDetection& detections, CameraCalibration* c,
                        const std::function<void(const std::string&)>& progress = {});

}  // namespace orthocal::camera
