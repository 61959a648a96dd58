#pragma once
// compare's pose estimator for held-out views, the same for every method: the pose of a board
// seen by a calibrated camera (its intrinsics fixed), from some of its corners. A start from
// OpenCV's PnP (IPPE for a flat board) on the corners' normalised pinhole coordinates, then
// Levenberg–Marquardt on the pixel residuals through the method's own projection.

#include <array>
#include <functional>
#include <optional>
#include <vector>

#include <Eigen/Core>

namespace orthocal::compare {

// A method's projection of a camera-frame point; nullopt where it has none.
using Projection = std::function<std::optional<Eigen::Vector2d>(const Eigen::Vector3d&)>;

// (Rodrigues rotation, translation), camera_from_board. `normalised` holds each corner's (x/z, y/z)
// under the method (nullopt where it cannot say: those corners are left out of the start only).
// Where fewer than 4 have one, the others are placed by inverting `project` numerically. Throws
// InputError for fewer than 4 corners with a start even then, or when PnP fails (IPPE, then
// SQPnP).
std::array<double, 6> FitViewPose(const Projection& project,
                                  const std::vector<Eigen::Vector3d>& board,
                                  const std::vector<std::optional<Eigen::Vector2d>>& normalised,
                                  const std::vector<Eigen::Vector2d>& pixel);

// p_camera = R(pose) b + t.
Eigen::Vector3d ApplyPose(const std::array<double, 6>& pose, const Eigen::Vector3d& board);

}  // namespace orthocal::compare
