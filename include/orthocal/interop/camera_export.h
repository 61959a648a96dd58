#pragma once
// Exports of a calibration into the formats other tools read (docs/formats.md, "Exports"):
// OpenCV's FileStorage yml, a Kalibr camchain, an mrcal .cameramodel, a ROS camera_info yaml,
// and remap maps (.npy or OpenCV yml).
//
// orthocal's lens model is a polynomial over the whole frame; OpenCV's, Kalibr's, mrcal's and
// ROS's are a pinhole K with a few distortion coefficients. The classical formats therefore hold a
// best fit of that model to orthocal's own projection:
//
//   grid pixel w of the covered frame ──orthocal unproject──▶ ray r ──R──▶ ──classical model──▶ w'
//
// K, the coefficients and the rotation between the two camera frames (ClassicalFit::rotation)
// minimise Σ |w' − w|² (Ceres, Levenberg–Marquardt) over a grid of the
// covered frame (inside some used view's corner hull), and |w' − w| is reported as RMS and max over
// a second grid offset by half a step, so the figure is not the fit's own residual. Every
// classical model here takes rays in front of the camera (z > 0) only: a covered pixel whose ray
// is at or past 90° from the axis cannot be held, and is counted.
//
// The maps are orthocal's projection itself, sampled at every pixel: the only export that is exact
// (up to float32 and the undistorter's interpolation between nodes, also reported).
//
//   interop::ClassicalFit f = interop::FitClassical(model, interop::ClassicalModel::kBrown5,
//   level); std::string yml = interop::OpenCvYaml(f);

#include <array>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core/mat.hpp>

#include "orthocal/model/camera_model.h"
#include "orthocal/model/classical_model.h"
#include "orthocal/model/plane_model.h"

namespace orthocal::interop {

// The models an export fits (model/classical_model.h): every one but thin prism.
using model::ClassicalModel;
// ClassicalModelFromName for the models an export can fit; nullopt for another name.
std::optional<ClassicalModel> ExportModelFromName(const std::string& name);

struct ClassicalFit {
  ClassicalModel model = ClassicalModel::kBrown5;
  int width = 0, height = 0;
  double level = 1.0;  // the level of orthocal's geometry the fit was made at
  double fx = 0, fy = 0, cx = 0, cy = 0;
  std::vector<double> dist;  // OpenCV's order (above)
  // The classical model's camera frame against orthocal's: p_classical = R(rotation) p_orthocal
  // (angle-axis, radians). A camera frame is a gauge: orthocal fixes its own by the principal
  // point and the pixel rows (model/camera_model.h), a pinhole K by its optical axis, and where the
  // lens's distortion centre is not orthocal's axis the two differ by a small rotation. The fit
  // finds it; intrinsics are used in their own frame, and poses of orthocal's frame are rotated by
  // it.
  Eigen::Vector3d rotation = Eigen::Vector3d::Zero();
  Eigen::Matrix3d RotationMatrix() const;
  // Over the evaluation grid of the covered frame: |classical(ray) − pixel|, px.
  int points = 0;
  double rms = 0, max = 0;
  int unrepresentable = 0;      // covered grid pixels whose ray is at or past 90° (not in rms/max)
  double covered_fraction = 0;  // of the frame, by the grid
};

// orthocal's projection sampled for the fits: the covered pixels of the fit grid and of the
// check grid (offset by half a step) with their rays. Unprojecting them is most of a fit's cost,
// so one grid serves every model tried.
struct ClassicalGrid {
  struct Sample {
    Eigen::Vector3d ray;
    Eigen::Vector2d pixel;
  };
  std::string source;  // the model's file, for messages
  int width = 0, height = 0;
  double level = 1.0;
  double start[4] = {0, 0, 0, 0};  // fx, fy, cx, cy of orthocal's pinhole at the axis
  std::vector<Sample> fit, check;
  int check_total = 0, check_covered = 0, check_unrepresentable = 0;  // of the check grid's pixels
};
ClassicalGrid SampleClassicalGrid(const model::CameraModel& model, double level);

// The classical model fitted to orthocal's projection on the grid. Throws InputError when the
// covered frame has too few pixels with rays in front of the camera to fit it.
ClassicalFit FitClassical(const ClassicalGrid& grid, ClassicalModel kind);
// The same, sampling the grid at `level` first.
ClassicalFit FitClassical(const model::CameraModel& model, ClassicalModel kind, double level);

// The export formats of a classical model: "opencv", "kalibr", "mrcal", "ros". The models each
// can hold, simplest first: Kalibr's radtan-4 and equidistant fisheye, mrcal's rational-8 (its
// LENSMODEL_OPENCV8), and OpenCV's and ROS's Brown–Conrady 5, fisheye and rational-8. Throws
// InputError for another format, naming `flag`.
std::vector<ClassicalModel> ExportCandidates(const std::string& format, const std::string& flag);

// The export's choice among `candidates`, each fitted to the camera model's projection at `level`
// (one grid for all): the first, simplest, whose RMS is within 10 % (or 0.005 px) of the best.
struct ClassicalChoice {
  std::vector<ClassicalFit> fits;  // in the candidates' order
  size_t chosen = 0;
  const ClassicalFit& fit() const { return fits[chosen]; }
};
ClassicalChoice ChooseClassical(const model::CameraModel& model, double level,
                                const std::vector<ClassicalModel>& candidates);

// The file of a fit in an export format (OpenCvYaml, KalibrCamchain, MrcalCameraModel,
// RosCameraInfo); throws InputError for a model the format cannot hold.
std::string ExportText(const std::string& format, const ClassicalFit& fit,
                       const std::string& source);

// The pixel of a point of orthocal's camera frame under the fit (rotated into the fit's own frame);
// nullopt behind the camera.
std::optional<Eigen::Vector2d> ProjectClassical(const ClassicalFit& fit,
                                                const Eigen::Vector3d& point);

// The texts of the classical formats (docs/formats.md). `source` (the calib.json path) is noted
// in each.
std::string OpenCvYaml(const ClassicalFit& fit, const std::string& source);
// Kalibr's camchain: kRadtan4 (pinhole-radtan) or kFisheye4 (pinhole-equi).
std::string KalibrCamchain(const ClassicalFit& fit, const std::string& source);
// mrcal's .cameramodel: kRational8 (LENSMODEL_OPENCV8) or kBrown5 (LENSMODEL_OPENCV5), identity
// extrinsics.
std::string MrcalCameraModel(const ClassicalFit& fit, const std::string& source);
// The same with the camera's extrinsics rt_cam_ref (mrcal's: Rodrigues r, then t, p_cam =
// R(r) p_ref + t), `reference` saying in a comment what the reference frame is.
std::string MrcalCameraModel(const ClassicalFit& fit, const std::string& source,
                             const std::array<double, 6>& rt_cam_ref, const std::string& reference);
// ROS's camera_info yaml (camera_calibration_parsers' layout): plumb_bob (kBrown5),
// rational_polynomial (kRational8) or equidistant (kFisheye4).
std::string RosCameraInfo(const ClassicalFit& fit, const std::string& source);
// The same with the camera's name, its rectification R and its projection P (row by row): a
// rectified stereo pair's camera (rig_export.h).
std::string RosCameraInfo(const ClassicalFit& fit, const std::string& source,
                          const std::string& name, const std::array<double, 9>& rectification,
                          const std::array<double, 12>& projection);

// remap maps: the source pixel of every output pixel, CV_32FC1 each.
struct RemapMaps {
  cv::Mat map_x, map_y;
  Eigen::Matrix3d camera_matrix = Eigen::Matrix3d::Identity();  // the output's K (camera model)
  bool has_camera_matrix = false;
  // The interpolated maps against per-pixel evaluation of the model, px.
  double interpolation_max = 0;
};
// The maps of undistort's camera-model correction (a pinhole image, K as getOptimalNewCameraMatrix
// with `alpha`), and of a plane model's camera-frame correction, at `level`.
RemapMaps CameraRemapMaps(const model::CameraModel& model, double alpha, double level);
RemapMaps PlaneRemapMaps(const model::PlaneModel& model, double level);

// A .npy file (format version 1.0) of one float32 array of shape (height, width, 2): x, y per
// pixel, which cv2.remap takes as map1 with map2 None.
std::string NpyMaps(const RemapMaps& maps);
// OpenCV FileStorage yml with mapx, mapy (and camera_matrix where there is one).
std::string OpenCvMapsYaml(const RemapMaps& maps, const std::string& source);

}  // namespace orthocal::interop
