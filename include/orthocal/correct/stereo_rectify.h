#pragma once
// A rig's stereo pair rectified with orthocal's own lens models (undistort --rectify): both
// cameras turned to one orientation whose x axis runs along the baseline, and one pinhole K for
// both, so that a point's two images lie on one row and its disparity is f·B / depth.
//
//   p_rect = R_c p_c   for each camera c of the pair (a, the left; b, the right)
//   x: from camera a's centre to b's; z: the mean of the two optical axes, made orthogonal to x;
//   y = z × x. K: the focal length of the narrower camera's pinhole at its axis (the smaller of
//   the two cameras' fx and fy there), no skew, and one principal point for both (disparity 0 at
//   infinity), where the mean of the two axes lands, at the centre of the output.
//
// The maps are orthocal's projection at every output pixel (correct/camera_undistort.h with
// the rotation and K above); no classical model stands between.

#include <optional>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "orthocal/model/rig_model.h"

namespace orthocal::correct {

struct PairRectification {
  size_t a = 0, b = 1;  // the rig's cameras: left, right
  Eigen::Matrix3d rect_from_a = Eigen::Matrix3d::Identity(),
                  rect_from_b = Eigen::Matrix3d::Identity();
  Eigen::Matrix3d k = Eigen::Matrix3d::Identity();  // of both rectified images
  cv::Size size;
  double baseline = 0;  // board units
  // The rectified pixel of camera `side`'s (0: a, 1: b) pixel; nullopt where it does not
  // unproject or its ray is not in front of the rectified camera.
  std::optional<Eigen::Vector2d> Rectified(const model::RigModel& rig, int side,
                                           const Eigen::Vector2d& pixel) const;
};

// Throws InputError for a camera index outside the rig, a == b, or two cameras at one place.
// `size`: the outputs' (default the first camera's frame).
PairRectification RectifyPair(const model::RigModel& rig, size_t a, size_t b,
                              std::optional<cv::Size> size = std::nullopt);

// The epipolar check of a rectified pair: the vertical disparity y_a − y_b of corners seen in
// both cameras, each rectified from its pixel; only corners where both lens models were fitted
// (inside some used view's corner hull: beyond it they extrapolate), the others counted.
struct EpipolarCheck {
  int points = 0;
  int uncovered = 0;                  // left out: outside one camera's covered frame
  double rms = 0, max = 0, mean = 0;  // px
  double median = 0;                  // of |y_a − y_b|, px: one bad corner does not move it
};
EpipolarCheck CheckEpipolar(const model::RigModel& rig, const PairRectification& r,
                            const std::vector<Eigen::Vector2d>& pixels_a,
                            const std::vector<Eigen::Vector2d>& pixels_b);

}  // namespace orthocal::correct
