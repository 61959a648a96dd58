#pragma once
// The HTML report of a rig (orthocal calibrate --report on captures that name their cameras):
// each camera's own report in DIR/<camera>/, and DIR/index.html with the rig's verdict, its
// cameras side by side (their coverage), the extrinsics with their uncertainty, and the epipolar
// check of the rectified pair on the rig's own corners.

#include <string>
#include <vector>

#include "orthocal/camera/rig_calibration.h"
#include "orthocal/correct/stereo_rectify.h"
#include "orthocal/model/rig_model.h"
#include "orthocal/verdict/quality_verdict.h"

namespace orthocal::report {

// The pair the check was made on, and its figures (no pair: `pair_checked` false).
struct RigEpipolar {
  bool pair_checked = false;
  std::string left, right;
  correct::EpipolarCheck check;
};

// Writes into `dir` (created if missing), every file through a temporary file and a rename;
// `camera_verdicts` are each camera's (verdict::CameraVerdict). Returns the path of index.html.
std::string WriteRigReport(const std::string& dir, const camera::RigCalibration& calibration,
                           const model::RigModel& rig, const verdict::Verdict& verdict,
                           const std::vector<verdict::Verdict>& camera_verdicts,
                           const RigEpipolar& epipolar);

}  // namespace orthocal::report
