#pragma once
// A camera model against the simulator's truth: the projection error over the frame the views
// cover, after the best rotation between the two camera frames (a calibration fixes its own
// gauge, which is the truth's only up to a small rotation; mrcal compares projections the same
// way). For tests and the accuracy figures of docs/calibration.md.

#include <cmath>
#include <optional>
#include <vector>

#include <Eigen/Dense>
#include <Eigen/Geometry>

#include "orthocal/model/camera_model.h"
#include "orthocal/sim/camera_model.h"

namespace orthocal {

struct TruthError {
  double rms = 0, max = 0;
  double same_frame_rms = 0;                           // before the rotation is fitted
  double rotation_deg = 0;                             // the fitted rotation between the frames
  Eigen::Vector3d rotation = Eigen::Vector3d::Zero();  // its angle-axis vector, applied to rays
  int points = 0;                                      // grid pixels compared
};

// The error of `project`(Q·ray_i) against pixel_i, Q the rotation that minimises it (Gauss–Newton
// on its three angles, from the identity): how far two camera frames' projections are apart once
// their gauges are aligned. A failed projection counts as 1000 px.
template <typename Project>
TruthError RotationAlignedError(const std::vector<Eigen::Vector2d>& pixels,
                                const std::vector<Eigen::Vector3d>& rays, const Project& project) {
  auto residuals = [&](const Eigen::Vector3d& w) {
    const Eigen::Matrix3d q = w.norm() > 0
                                  ? Eigen::AngleAxisd(w.norm(), w.normalized()).toRotationMatrix()
                                  : Eigen::Matrix3d::Identity();
    Eigen::VectorXd r(2 * static_cast<Eigen::Index>(pixels.size()));
    for (size_t i = 0; i < pixels.size(); ++i) {
      const std::optional<Eigen::Vector2d> p = project(Eigen::Vector3d(q * rays[i]));
      const Eigen::Vector2d d = p ? Eigen::Vector2d(*p - pixels[i]) : Eigen::Vector2d(1e3, 1e3);
      r.segment<2>(2 * static_cast<Eigen::Index>(i)) = d;
    }
    return r;
  };
  TruthError out;
  out.points = static_cast<int>(pixels.size());
  if (pixels.empty()) return out;
  Eigen::Vector3d w = Eigen::Vector3d::Zero();
  out.same_frame_rms = std::sqrt(residuals(w).squaredNorm() / pixels.size());
  for (int it = 0; it < 8; ++it) {
    const Eigen::VectorXd r = residuals(w);
    Eigen::MatrixXd j(r.size(), 3);
    for (int k = 0; k < 3; ++k) {
      Eigen::Vector3d h = w;
      h[k] += 1e-7;
      j.col(k) = (residuals(h) - r) / 1e-7;
    }
    w -= (j.transpose() * j).ldlt().solve(j.transpose() * r);
  }
  const Eigen::VectorXd r = residuals(w);
  out.rms = std::sqrt(r.squaredNorm() / pixels.size());
  for (size_t i = 0; i < pixels.size(); ++i)
    out.max = std::max(out.max, std::hypot(r[2 * i], r[2 * i + 1]));
  out.rotation_deg = w.norm() * 180.0 / M_PI;
  out.rotation = w;
  return out;
}

// Pixels `step` apart inside `covered` where the truth has a ray r(p); `project` maps Q·r(p) to
// a pixel; Q by Gauss–Newton on its three angles. Any model can be measured this way (OpenCV's
// with an identity pose).
template <typename Project, typename Covered>
TruthError ProjectionErrorAgainstTruth(const Project& project, const Covered& covered,
                                       const sim::CameraModel& truth, double step = 8.0) {
  std::vector<Eigen::Vector2d> pixels;
  std::vector<Eigen::Vector3d> rays;
  for (double y = 0.5 * step; y < truth.height; y += step) {
    for (double x = 0.5 * step; x < truth.width; x += step) {
      const Eigen::Vector2d p(x - 0.5, y - 0.5);
      if (!covered(p)) continue;
      const auto ray = truth.Unproject(p);
      if (!ray) continue;
      pixels.push_back(p);
      rays.push_back(ray->normalized());
    }
  }
  return RotationAlignedError(pixels, rays, project);
}

// A camera model over the frame its views cover, at `level`.
inline TruthError ProjectionErrorAgainstTruth(const model::CameraModel& m,
                                              const sim::CameraModel& truth, double level = 1.0,
                                              double step = 8.0) {
  const model::CoverageIndex coverage = model::CoverageIndex::OfViews(m.views);
  return ProjectionErrorAgainstTruth([&](const Eigen::Vector3d& p) { return m.Project(p, level); },
                                     [&](const Eigen::Vector2d& p) { return coverage.Inside(p); },
                                     truth, step);
}

}  // namespace orthocal
