#pragma once
// "Is it good?": a calibration's quality checks, each with its figure, threshold and a status of
// pass, warn or fail, and the worst of them as the verdict. calibrate prints them, writes them in
// --json and the report (docs/calibration.md, "The verdict").
//
//  check            figure                                          pass      warn       fail
//  coverage         fraction of the frame inside the corners' hull  ≥ 0.5     ≥ 0.25     < 0.25
//  residual         fit RMS / the noise estimate (σ̂, or √2 σ̂ px)    ≤ 1.5     ≤ 3        > 3
//  held_out         held-out RMS / fit RMS (LOO tags or views)      ≤ 2       ≤ 4        > 4
//  views            views used (camera)                             ≥ 10      ≥ 6        < 6
//  tilt             widest angle between two views' board normals   ≥ 20°     ≥ 10°      < 10°
//  outliers         fraction of observations excluded               ≤ 1 %     ≤ 5 %      > 5 %
//  levels           one pose: the captures' white against their      ≤ 5 %     —          > 5 %, or
//                   levels, the largest relative spread at one level                     a capture
//                   or
//                                                                                       set refused
//                   camera: the photometry's held-out level error    ≤ 5 %     ≤ 10 %     > 10 %
//  saturation       fraction of intensity samples clipped           ≤ 0.5 %   ≤ 2 %      > 2 %
//
// A check that does not apply (tilt for one pose, levels without intensities) is "n/a" and does
// not count.

#include <string>
#include <vector>

#include "orthocal/detect/manifest_detection.h"
#include "orthocal/model/camera_model.h"
#include "orthocal/plane/calibration.h"

namespace orthocal::verdict {

struct QualityCheck {
  std::string name;       // coverage, residual, held_out, views, tilt, outliers, levels, saturation
  std::string status;     // "pass", "warn", "fail" or "n/a"
  double value = 0;       // the figure (NaN for n/a)
  std::string unit;       // "fraction", "ratio", "views", "deg"
  std::string threshold;  // how the status follows from the figure, for people
  std::string detail;     // what it means here, and what to do about a warn or fail
};

struct Verdict {
  std::string status = "pass";  // the worst of the checks
  std::vector<QualityCheck> checks;
};

// The plane model of one pose, from its calibration and the detections it was fitted to (the
// screened-out captures count against the levels check).
Verdict PlaneVerdict(const plane::Calibration& calibration,
                     const detect::ManifestDetection& detections);
// A camera model of many views.
Verdict CameraVerdict(const model::CameraModel& model);

}  // namespace orthocal::verdict
