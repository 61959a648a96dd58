#pragma once
// The classical geometric baselines: OpenCV's pinhole camera models, fitted by calibrateCamera
// (or cv::fisheye::calibrate) to the same corners orthocal fits, and used to predict where
// held-out board points appear.
//
// Models (the number is the distortion coefficients):
//  * kBrown5:      k1 k2 p1 p2 k3
//  * kRational8:   + k4 k5 k6 (CALIB_RATIONAL_MODEL)
//  * kThinPrism12: + s1 s2 s3 s4 (CALIB_RATIONAL_MODEL | CALIB_THIN_PRISM_MODEL)
//  * kFisheye4:    cv::fisheye, k1..k4 of the equidistant (Kannala–Brandt) model
//
// Flags. A single planar pose cannot separate the focal length, the principal point and the pose
// (a homography has 8 degrees of freedom, pose and intrinsics 9 or more), so with one view:
//  * the principal point is fixed at the image centre ((w−1)/2, (h−1)/2), the aspect ratio at 1
//    (fisheye: fx and fy free, skew 0), and the focal length starts from a guess (below):
//    CALIB_USE_INTRINSIC_GUESS | CALIB_FIX_PRINCIPAL_POINT | CALIB_FIX_ASPECT_RATIO;
//  * the focal-length guess solves Zhang's two constraints on the board-to-image homography for
//    one unknown f, with the principal point at the centre; where the view is too close to
//    fronto-parallel for that (f² not positive), it is the image's larger side.
// With several views (one pose each, "poses": "multi"), OpenCV initialises the intrinsics itself
// and only the aspect ratio is fixed at 1 (CALIB_FIX_ASPECT_RATIO, as in OpenCV's own sample
// calibration of left*.jpg); fisheye fixes the skew (CALIB_FIX_SKEW) and recomputes extrinsics.
// Every solve runs up to 100 Levenberg–Marquardt iterations (COUNT + EPS, ε = DBL_EPSILON).

#include <array>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "orthocal/model/classical_model.h"

namespace orthocal::classical {

// The models OpenCV's calibrateCamera fits (model/classical_model.h), in compare's order:
// opencv-5, opencv-rational-8, opencv-thinprism-12, opencv-fisheye-4.
std::vector<model::ClassicalModel> AllCameraModels();

// One view: board points (z = 0) and their pixels, OpenCV's pixel convention.
struct View {
  std::vector<Eigen::Vector2d> board;
  std::vector<Eigen::Vector2d> pixel;
};

struct CameraFit {
  using Pose = std::array<double, 6>;  // Rodrigues rotation, translation (camera_from_board)
  model::ClassicalModel model = model::ClassicalModel::kBrown5;
  double fx = 0, fy = 0, cx = 0, cy = 0;
  std::vector<double> dist;
  std::vector<std::array<double, 6>> poses;  // per view: Rodrigues rotation, translation
  int params = 0;     // free parameters: intrinsics + distortion + 6 per view
  double rms = 0;     // RMS reprojection distance over every point, px (OpenCV's own figure)
  std::string flags;  // the flags used, for reports
};

// How OpenCV is run. The defaults are those above; compare's multi-view protocol
// (docs/comparison.md) runs CALIB_USE_LU, up to 1000 iterations, and starts the rational and
// thin-prism models from the 5-coefficient fit.
struct FitCameraOptions {
  int max_iterations = 100;
  bool use_lu = false;  // CALIB_USE_LU (faster; the default SVD is more robust to rank loss)
  bool start_from_brown5 =
      false;                     // rational and thin prism: CALIB_USE_INTRINSIC_GUESS from opencv-5
  bool fix_aspect_ratio = true;  // several views: CALIB_FIX_ASPECT_RATIO, as OpenCV's sample does
};

// Throws InputError when there are no views or a view has fewer than 4 points, and
// NumericalFailure when the solver fails or returns non-finite parameters (naming the model and
// OpenCV's message).
CameraFit FitCamera(model::ClassicalModel model, const std::vector<View>& views, int width,
                    int height, const FitCameraOptions& options = {});

// The pixels of board points (z = 0) seen in view `view` of the fit.
std::vector<Eigen::Vector2d> Project(const CameraFit& fit, int view,
                                     const std::vector<Eigen::Vector2d>& board);
// The same under a pose of one's own (Rodrigues rotation, translation).
std::vector<Eigen::Vector2d> ProjectWithPose(const CameraFit& fit,
                                             const std::array<double, 6>& pose,
                                             const std::vector<Eigen::Vector3d>& board);
// The normalised pinhole coordinates (x/z, y/z) of pixels under the fit's intrinsics (OpenCV's
// undistortPoints, or its fisheye form).
std::vector<Eigen::Vector2d> Normalise(const CameraFit& fit,
                                       const std::vector<Eigen::Vector2d>& pixel);

}  // namespace orthocal::classical
