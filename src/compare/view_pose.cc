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

// The normalised point (x, y) whose ray (x, y, 1) the method projects onto `pixel`: Gauss–Newton
// with forward-difference derivatives from `guess`, halving steps that do not help; nullopt
// unless it lands within 0.5 px. For held-out corners the method's own inverse cannot place (a
// polynomial inverse outside the frame it was fitted on), so that the pose still has a start.
std::optional<Eigen::Vector2d> InvertProjection(const Projection& project,
                                                const Eigen::Vector2d& pixel,
                                                Eigen::Vector2d guess) {
  const auto residual = [&](const Eigen::Vector2d& x) -> std::optional<Eigen::Vector2d> {
    const auto p = project(Eigen::Vector3d(x.x(), x.y(), 1.0));
    if (!p || !p->allFinite()) return std::nullopt;
    return Eigen::Vector2d(*p - pixel);
  };
  auto r = residual(guess);
  for (int it = 0; it < 40 && r; ++it) {
    if (r->norm() < 1e-6) break;
    Eigen::Matrix2d j;
    for (int k = 0; k < 2; ++k) {
      Eigen::Vector2d moved = guess;
      moved[k] += 1e-6;
      const auto rk = residual(moved);
      if (!rk) return std::nullopt;
      j.col(k) = (*rk - *r) / 1e-6;
    }
    if (std::abs(j.determinant()) < 1e-12) return std::nullopt;
    Eigen::Vector2d step = -j.inverse() * *r;
    bool improved = false;
    for (int half = 0; half < 12 && !improved; ++half, step *= 0.5) {
      const auto rn = residual(guess + step);
      if (rn && rn->norm() < r->norm()) {
        guess += step;
        r = rn;
        improved = true;
      }
    }
    if (!improved) break;
  }
  if (!r || r->norm() > 0.5) return std::nullopt;
  return guess;
}

}  // namespace

Eigen::Vector3d ApplyPose(const std::array<double, 6>& pose, const Eigen::Vector3d& board) {
  const Eigen::Vector3d r(pose[0], pose[1], pose[2]);
  const double angle = r.norm();
  const Eigen::Matrix3d rot = angle > 0 ? Eigen::AngleAxisd(angle, r / angle).toRotationMatrix()
                                        : Eigen::Matrix3d::Identity();
  return rot * board + Eigen::Vector3d(pose[3], pose[4], pose[5]);
}

namespace {

// Each corner's start: the method's normalised point, and where fewer than 4 have one, the
// others by inverting the method's projection numerically.
std::vector<std::optional<Eigen::Vector2d>> Starts(
    const Projection& project, const std::vector<std::optional<Eigen::Vector2d>>& normalised,
    const std::vector<Eigen::Vector2d>& pixel) {
  std::vector<std::optional<Eigen::Vector2d>> start = normalised;
  const auto placed = [&](size_t i) { return start[i] && start[i]->allFinite(); };
  int count = 0;
  for (size_t i = 0; i < start.size(); ++i) count += placed(i) ? 1 : 0;
  if (count < 4) {
    // Too few for a pose: the others by inverting the method's projection numerically, nearest
    // first, each from its nearest placed neighbour's point (in pixels), so that the inversion
    // stays on the branch the placed ones are on (a lens polynomial folds back beyond its
    // range); the first from the axis where none is placed.
    std::vector<bool> tried(start.size(), false);
    for (;;) {
      size_t best = start.size();
      double best_d = 1e300;
      Eigen::Vector2d guess = Eigen::Vector2d::Zero();
      for (size_t i = 0; i < start.size(); ++i) {
        if (placed(i) || tried[i]) continue;
        for (size_t k = 0; k < start.size(); ++k) {
          if (!placed(k)) continue;
          const double d = (pixel[i] - pixel[k]).squaredNorm();
          if (d < best_d) best_d = d, best = i, guess = *start[k];
        }
        if (count == 0 && best == start.size()) best = i;
      }
      if (best == start.size()) break;
      tried[best] = true;
      if ((start[best] = InvertProjection(project, pixel[best], guess))) ++count;
    }
  }
  return start;
}

// cv::solvePnP on the starts, then Levenberg–Marquardt on the method's projection.
std::array<double, 6> PoseFromStarts(const Projection& project,
                                     const std::vector<Eigen::Vector3d>& board,
                                     const std::vector<std::optional<Eigen::Vector2d>>& start,
                                     const std::vector<Eigen::Vector2d>& pixel) {
  std::vector<cv::Point3d> object;
  std::vector<cv::Point2d> image;
  bool planar = true;
  for (size_t i = 0; i < board.size(); ++i) {
    const std::optional<Eigen::Vector2d>& n = start[i];
    if (!n || !n->allFinite()) continue;
    object.emplace_back(board[i].x(), board[i].y(), board[i].z());
    image.emplace_back(n->x(), n->y());
    planar = planar && board[i].z() == 0;
  }
  if (object.size() < 4)
    throw InputError("a held-out pose needs 4 corners with a start, got " +
                     std::to_string(object.size()));
  cv::Mat rvec, tvec;
  try {
    // IPPE gives up on a degenerate half (its corners nearly on a line), leaving no pose; SQPnP
    // takes any configuration.
    bool solved = cv::solvePnP(object, image, cv::Mat::eye(3, 3, CV_64F), cv::Mat(), rvec, tvec,
                               false, planar ? cv::SOLVEPNP_IPPE : cv::SOLVEPNP_ITERATIVE);
    if (!solved || rvec.total() != 3 || tvec.total() != 3)
      solved = cv::solvePnP(object, image, cv::Mat::eye(3, 3, CV_64F), cv::Mat(), rvec, tvec, false,
                            cv::SOLVEPNP_SQPNP);
    if (!solved || rvec.total() != 3 || tvec.total() != 3)
      throw InputError("cv::solvePnP found no pose for a held-out view's " +
                       std::to_string(object.size()) + " corners");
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

}  // namespace

std::array<double, 6> FitViewPose(const Projection& project,
                                  const std::vector<Eigen::Vector3d>& board,
                                  const std::vector<std::optional<Eigen::Vector2d>>& normalised,
                                  const std::vector<Eigen::Vector2d>& pixel) {
  const std::array<double, 6> pose =
      PoseFromStarts(project, board, Starts(project, normalised, pixel), pixel);
  // A pose that fits its own corners to worse than 2 px RMS started from a method's inverse that
  // disagrees with its projection (the joint cross-check's model keeps the alternation's): once
  // more from the projection alone, inverted numerically, and the better of the two.
  const double cost = Residuals(project, pose, board, pixel).squaredNorm();
  if (cost <= 4.0 * static_cast<double>(board.size())) return pose;
  try {
    const std::array<double, 6> again = PoseFromStarts(
        project, board,
        Starts(project, std::vector<std::optional<Eigen::Vector2d>>(board.size()), pixel), pixel);
    if (Residuals(project, again, board, pixel).squaredNorm() < cost) return again;
  } catch (const InputError&) {  // no better start: the first pose stands
  }
  return pose;
}

}  // namespace orthocal::compare
