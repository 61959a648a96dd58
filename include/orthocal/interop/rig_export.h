#pragma once
// Exports of a rig's calibration (docs/formats.md, "Exports of a rig"): each camera's classical
// model fitted to orthocal's projection as for one camera (camera_export.h), one model kind for
// every camera, and the rig's extrinsics carried into the classical models' frames. A classical
// frame is orthocal's turned by its fit's rotation C (p_classical = C p_orthocal), so camera b
// from camera a is, in the classical frames,
//
//   R = C_b R_ab C_aᵀ,   T = C_b t_ab      (p_b = R p_a + T, OpenCV's stereoCalibrate convention)
//
//   interop::RigClassical r = interop::FitRigClassical(rig, level, candidates);
//   interop::StereoRectification s = interop::RectifyStereo(r, 0, 1, 0.0);
//   std::string yml = interop::OpenCvStereoYaml(r, 0, 1, s, "rig.json");

#include <string>
#include <vector>

#include <Eigen/Core>

#include "orthocal/interop/camera_export.h"
#include "orthocal/model/rig_model.h"

namespace orthocal::interop {

struct RigClassical {
  std::vector<std::string> ids;
  std::string units;  // of the translations: the board's
  int reference = 0;
  // Per camera: every candidate's fit; `chosen` is the same kind for all.
  std::vector<ClassicalChoice> choices;
  // Per camera, its classical frame from the reference camera's classical frame.
  std::vector<Eigen::Matrix3d> rotation;
  std::vector<Eigen::Vector3d> translation;
  const ClassicalFit& fit(size_t c) const { return choices[c].fit(); }
  // Camera b from camera a, classical frames: p_b = R p_a + T.
  Eigen::Matrix3d R(size_t a, size_t b) const;
  Eigen::Vector3d T(size_t a, size_t b) const;
};

// Every camera's candidates fitted at `level` (ChooseClassical), then the kind chosen for all:
// the first, simplest, whose worst camera's RMS is within 10 % (or 0.005 px) of the best worst.
RigClassical FitRigClassical(const model::RigModel& rig, double level,
                             const std::vector<ClassicalModel>& candidates);

// A stereo pair's rectification by OpenCV (cv::stereoRectify, or cv::fisheye::stereoRectify for
// fisheye-4 models) from the exported models, with CALIB_ZERO_DISPARITY and `alpha` (0: only
// valid pixels, 1: every source pixel; fisheye: its balance), at the image size of a; and the
// pair's essential and fundamental matrices E = [T]× R, F = K_b⁻ᵀ E K_a⁻¹.
struct StereoRectification {
  Eigen::Matrix3d R1, R2, E, F;
  Eigen::Matrix<double, 3, 4> P1, P2;
  Eigen::Matrix4d Q;
  double alpha = 0;
};
StereoRectification RectifyStereo(const RigClassical& rig, size_t a, size_t b, double alpha);

// OpenCV FileStorage yml of the pair a (left, 1), b (right, 2): K1, D1, K2, D2, R, T, E, F, R1,
// R2, P1, P2, Q and the image size, with each camera's rotation from orthocal's frame.
std::string OpenCvStereoYaml(const RigClassical& rig, size_t a, size_t b,
                             const StereoRectification& s, const std::string& source);
// A Kalibr camchain of every camera in the rig's order, T_cn_cnm1 from the one before.
std::string KalibrRigCamchain(const RigClassical& rig, const std::string& source);
// Camera c's mrcal .cameramodel, its extrinsics rt_cam_ref from the reference camera's
// classical frame.
std::string MrcalRigCameraModel(const RigClassical& rig, size_t c, const std::string& source);
// ROS camera_info of the pair's camera `side` (0: a, the left; 1: b), with its rectification
// and projection matrices.
std::string RosRigCameraInfo(const RigClassical& rig, size_t a, size_t b, int side,
                             const StereoRectification& s, const std::string& source);

}  // namespace orthocal::interop
