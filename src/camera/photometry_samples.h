#pragma once
// The samples of the photometry over the frame (camera/frame_photometry.h): which flats and white
// gaps of a camera calibration's views carry the level, and the flats sampled on a grid inside
// each view's corner hull. Private to the camera module.

#include <set>
#include <vector>

#include "orthocal/detect/capture_manifest.h"
#include "orthocal/detect/manifest_detection.h"
#include "orthocal/model/camera_model.h"
#include "photometry_physics.h"

namespace orthocal::camera {

// A flat of a used view, at a positive level.
struct PhotometryFlat {
  int view;
  const detect::ManifestImage* image;
};

// The flats of the used views at positive levels and, for a view without any, the white gaps of
// its captures (from `detections`, when given); with the levels they are at.
struct PhotometrySources {
  std::vector<PhotometryFlat> flats;
  std::vector<PhotometrySample> white;
  std::set<double> levels;
};
PhotometrySources FindPhotometrySources(const detect::CaptureManifest& manifest,
                                        const model::CameraModel& m,
                                        const detect::ManifestDetection* detections);

// The samples' step (px): `finest`, or coarser (by 1.25 at a time) until the flats' hulls hold
// at most `max_samples` samples.
double PhotometrySampleStep(const std::vector<PhotometryFlat>& flats, const model::CameraModel& m,
                            double finest, int max_samples);

// Every flat sampled (detect::SampleFlat) on a grid `step` px apart within its view's hull
// (shrunk by 3 % towards its centroid: the board's white reaches past its corners, but the hull's
// own edge runs through tag corners), the flats in parallel. Throws InputError for a flat that
// cannot be read or has another size than the camera.
std::vector<PhotometrySample> SampleFlats(const std::vector<PhotometryFlat>& flats,
                                          const model::CameraModel& m, double step);

}  // namespace orthocal::camera
