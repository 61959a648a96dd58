#pragma once
// Calibrating a rig: several cameras that see one board at the same moments. Each camera keeps
// its own lens model (its own core and degrees, CalibrateCamera's), and the rig adds its
// extrinsics, each camera's frame from the reference camera's:
//
//   p_c = R_c (R_m b + t_m) + t_c   (moment m's board pose in the reference frame, camera c's
//                                     extrinsics; the reference camera's are the identity)
//
// Estimation (issue 28; the command line, exports and reports are still to come):
//  1. Each camera calibrated alone (CalibrateCamera), which gives its lens and a board pose for
//     every view it used.
//  2. The extrinsics' start: at every moment two cameras both used, R_c = R_c,m R_ref,mᵀ and
//     t_c = t_c,m − R_c t_ref,m; the median moment's (the one nearest to the others in rotation
//     and translation) is taken, so that a moment with a bad pose does not pull it.
//  3. Every camera's lens, the extrinsics and one board pose per moment refined at once on every
//     camera's corners (Ceres, Levenberg–Marquardt, the moments' poses eliminated first): each
//     lens keeps its gauge's roll (∂pixel_y/∂u1 = 0 at its axis) and its radial rows as an
//     affine-subspace manifold; where it has radial terms its principal point moves with the
//     poses (radial terms single out the lens's axis, as in one camera's coupled step), and
//     without them it stays where the camera's own calibration put it. A moment seen by one
//     camera only still helps that camera's lens.
//  4. The extrinsics' uncertainty: their covariance at the solution, σ̂² (JᵀJ)⁻¹ over every
//     parameter (the lenses and the moments included; directions of a high-degree lens that its
//     corners barely determine are left out, a pseudo-inverse), σ̂ from the residuals over their
//     degrees of freedom.
// Each camera's frame is its lens model's: where the lens finds its axis only weakly (through
// its radial terms), the frame, and the extrinsic rotation with it, turns with the principal
// point's error, by about δ / f; the covariance includes it.
//  5. Each camera's model made again at the joint solution (its P in closed form at the rig's
//     poses of its views, which is the joint P, then its inverse, uncertainty and summary as
//     CalibrateCamera makes them): what RigCamera::calibration holds, and calib.json writes.

#include <functional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "orthocal/camera/camera_calibration.h"
#include "orthocal/detect/manifest_detection.h"
#include "orthocal/model/camera_model.h"
#include "orthocal/model/rig_model.h"

namespace orthocal::camera {

// One camera's corners; its views' pose ids name the moments, and match across cameras.
struct RigCameraInput {
  std::string id;
  detect::ManifestDetection detections;
};

struct RigCalibrationOptions {
  CameraCalibrationOptions camera;  // for each camera's own calibration
  int reference = 0;                // the camera whose frame is the rig's
  // Moments the joint fit finds inconsistent (RigCalibration::inconsistent_moments): calibrated
  // again without them in every camera but the reference.
  bool leave_out_inconsistent_moments = true;
};

struct RigCamera {
  std::string id;
  // Its model at the rig's solution: the joint lens, its views at the rig's poses (stage 5).
  CameraCalibration calibration;
  double alone_rms = 0, alone_view_cv_rms = 0;  // its own calibration's (stage 1), px
  // This camera's frame from the reference camera's (identity for the reference).
  model::ViewPose camera_from_reference;
  // Of (angle-axis, translation): rad² and board units²; zero for the reference.
  Eigen::Matrix<double, 6, 6> covariance = Eigen::Matrix<double, 6, 6>::Zero();
  int moments_shared = 0;  // moments it and the reference camera both used
  int corners = 0;         // its corners in the joint refinement
  double rms = 0;          // their residual RMS there, px
};

// One camera's corners at one moment in the joint refinement.
struct RigMomentFit {
  std::string moment;
  int camera = 0;
  int corners = 0;
  double rms = 0;        // in the joint refinement, px
  double alone_rms = 0;  // of the same view in the camera's own calibration, px
};

struct RigCalibration {
  std::vector<RigCamera> cameras;
  int reference = 0;
  std::vector<std::string> moments;                   // every moment some camera used
  std::vector<model::ViewPose> reference_from_board;  // per moment, in the reference frame
  double rms = 0;                                     // all corners of the joint refinement, px
  double sigma = 0;                                   // σ̂, px per component
  int iterations = 0;
  std::vector<RigMomentFit> fits;  // every camera's corners at every moment it used
  // Moments whose corners fit far worse in the rig than in their camera's own calibration
  // (joint RMS above 3 × alone and 5 σ̂ above it): cameras not taken together (their
  // synchronisation), or a board that moved between the exposures. Each is named in `notes`.
  std::vector<std::string> inconsistent_moments;
  std::vector<std::string> notes;
};

// Throws InputError for fewer than two cameras, a reference out of range, two cameras with one
// id, a camera that cannot be calibrated (CalibrateCamera's errors, named by the camera), or a
// camera that shares no moment with the reference (directly: a chain through a third camera is
// not used yet). `progress` may be empty.
RigCalibration CalibrateRig(const std::vector<RigCameraInput>& cameras,
                            const RigCalibrationOptions& options = {},
                            const std::function<void(const std::string&)>& progress = {});

// What calib.json holds of a rig (model/rig_model.h); `manifest` names its source.
model::RigModel RigModelOf(const RigCalibration& rig, const std::string& manifest);

// The angle of the rotation between two poses' rotations, degrees: for comparing extrinsics.
double RotationDifferenceDeg(const model::ViewPose& a, const model::ViewPose& b);

}  // namespace orthocal::camera
