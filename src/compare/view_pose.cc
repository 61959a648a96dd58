#include "orthocal/compare/view_pose.h"

#include <cmath>

#include <Eigen/Cholesky>
#include <Eigen/Geometry>
#include <opencv2/calib3d.hpp>

#include "orthocal/core/error.h"

namespace orthocal::compare {
namespace {

// Residuals of all corners (2 per corner); a corner the method cannot project counts 1e3 px.
Eigen::VectorXd Residuals(const Projection& project, const std::array<double, 6>& pose,
                          const std::vector<Eigen::Vector3d>& board,
                          const std::vector<Eigen::Vector2d>& pixel) {
  Eigen::VectorXd r(2 * static_cast<Eigen::Index>(board.size()));
  for (size_t i = 0; i < board.size(); ++i) {
    const auto p = project(ApplyPose(pose, board[i]));
    const Eigen::Vector2d d =
        p && p->allFinite() ? Eigen::Vector2d(*p - pixel[i]) : Eigen::Vector2d(1e3, 1e3);
    r.segment<2>(2 * static_cast<Eigen::Index>(i)) = d;
  }
  return r;
}

}  // namespace

Eigen::Vector3d ApplyPose(const std::array<double, 6>& pose, const Eigen::Vector3d& board) {
  const Eigen::Vector3d r(pose[0], pose[1], pose[2]);
  const double angle = r.norm();
  const Eigen::Matrix3d rot = angle > 0 ? Eigen::AngleAxisd(angle, r / angle).toRotationMatrix()
                                        : Eigen::Matrix3d::Identity();
  return rot * board + Eigen::Vector3d(pose[3], pose[4], pose[5]);
}

std::array<double, 6> FitViewPose(const Projection& project,
                                  const std::vector<Eigen::Vector3d>& board,
                                  const std::vector<std::optional<Eigen::Vector2d>>& normalised,
                                  const std::vector<Eigen::Vector2d>& pixel) {
  std::vector<cv::Point3d> object;
  std::vector<cv::Point2d> image;
  bool planar = true;
  for (size_t i = 0; i < board.size(); ++i) {
    if (!normalised[i] || !normalised[i]->allFinite()) continue;
    object.emplace_back(board[i].x(), board[i].y(), board[i].z());
    image.emplace_back(normalised[i]->x(), normalised[i]->y());
    planar = planar && board[i].z() == 0;
  }
  if (object.size() < 4)
    throw InputError("a held-out pose needs 4 corners with a start, got " +
                     std::to_string(object.size()));
  cv::Mat rvec, tvec;
  try {
    cv::solvePnP(object, image, cv::Mat::eye(3, 3, CV_64F), cv::Mat(), rvec, tvec, false,
                 planar ? cv::SOLVEPNP_IPPE : cv::SOLVEPNP_ITERATIVE);
  } catch (const cv::Exception& e) {
    throw InputError("cv::solvePnP failed on a held-out view (" + e.err + ")");
  }
  std::array<double, 6> pose = {rvec.at<double>(0), rvec.at<double>(1), rvec.at<double>(2),
                                tvec.at<double>(0), tvec.at<double>(1), tvec.at<double>(2)};
  // Levenberg–Marquardt with forward-difference derivatives.
  Eigen::VectorXd r = Residuals(project, pose, board, pixel);
  double cost = r.squaredNorm(), lambda = 1e-4;
  for (int it = 0; it < 50; ++it) {
    Eigen::MatrixXd j(r.size(), 6);
    for (int k = 0; k < 6; ++k) {
      std::array<double, 6> moved = pose;
      const double h = 1e-7 * std::max(1.0, std::abs(pose[static_cast<size_t>(k)]));
      moved[static_cast<size_t>(k)] += h;
      j.col(k) = (Residuals(project, moved, board, pixel) - r) / h;
    }
    const Eigen::Matrix<double, 6, 6> jtj = j.transpose() * j;
    const Eigen::Matrix<double, 6, 1> g = j.transpose() * r;
    bool improved = false;
    for (int tries = 0; tries < 10 && !improved; ++tries) {
      Eigen::Matrix<double, 6, 6> a = jtj;
      a.diagonal() *= 1 + lambda;
      const Eigen::Matrix<double, 6, 1> step = -a.ldlt().solve(g);
      std::array<double, 6> next = pose;
      for (int k = 0; k < 6; ++k) next[static_cast<size_t>(k)] += step[k];
      const Eigen::VectorXd rn = Residuals(project, next, board, pixel);
      if (rn.squaredNorm() < cost) {
        const double gain = cost - rn.squaredNorm();
        pose = next, r = rn, cost = rn.squaredNorm(), lambda = std::max(1e-10, lambda / 10),
        improved = true;
        if (gain < 1e-14 * std::max(cost, 1e-30) || step.norm() < 1e-12) return pose;
      } else {
        lambda *= 10;
      }
    }
    if (!improved) break;
  }
  return pose;
}

}  // namespace orthocal::compare
