#include "orthocal/sim/camera_model.h"

#include <cmath>

#include <Eigen/LU>

#include "orthocal/core/error.h"

namespace orthocal::sim {
namespace {

// Brown–Conrady on normalised coordinates.
Eigen::Vector2d Distort(const CameraModel& c, const Eigen::Vector2d& n) {
  const double x = n.x(), y = n.y(), r2 = x * x + y * y;
  const double radial = 1 + r2 * (c.k1 + r2 * (c.k2 + r2 * c.k3));
  return {x * radial + 2 * c.p1 * x * y + c.p2 * (r2 + 2 * x * x),
          y * radial + c.p1 * (r2 + 2 * y * y) + 2 * c.p2 * x * y};
}

Eigen::Matrix2d DistortJacobian(const CameraModel& c, const Eigen::Vector2d& n) {
  const double x = n.x(), y = n.y(), r2 = x * x + y * y;
  const double radial = 1 + r2 * (c.k1 + r2 * (c.k2 + r2 * c.k3));
  const double dradial = c.k1 + r2 * (2 * c.k2 + 3 * r2 * c.k3);  // d radial / d r2
  Eigen::Matrix2d j;
  j(0, 0) = radial + x * dradial * 2 * x + 2 * c.p1 * y + c.p2 * 6 * x;
  j(0, 1) = x * dradial * 2 * y + 2 * c.p1 * x + c.p2 * 2 * y;
  j(1, 0) = y * dradial * 2 * x + c.p1 * 2 * x + 2 * c.p2 * y;
  j(1, 1) = radial + y * dradial * 2 * y + c.p1 * 6 * y + 2 * c.p2 * x;
  return j;
}

double KannalaBrandtTheta(const CameraModel& c, double theta) {
  const double t2 = theta * theta;
  return theta * (1 + t2 * (c.k1 + t2 * (c.k2 + t2 * (c.k3 + t2 * c.k4))));
}

double KannalaBrandtDerivative(const CameraModel& c, double theta) {
  const double t2 = theta * theta;
  return 1 + t2 * (3 * c.k1 + t2 * (5 * c.k2 + t2 * (7 * c.k3 + t2 * 9 * c.k4)));
}

// A fisheye's image radius over f at angle θ from the axis: θ_d(θ) for Kannala–Brandt,
// 2 tan(θ/2) (1 + k1 θ² + k2 θ⁴ + k3 θ⁶ + k4 θ⁸) for the stereographic lens; and its derivative.
double FisheyeRadius(const CameraModel& c, double theta) {
  if (c.distortion == CameraModel::Distortion::kKannalaBrandt) return KannalaBrandtTheta(c, theta);
  return 2 * std::tan(theta / 2) * KannalaBrandtTheta(c, theta) / theta;
}

double FisheyeDerivative(const CameraModel& c, double theta) {
  if (c.distortion == CameraModel::Distortion::kKannalaBrandt)
    return KannalaBrandtDerivative(c, theta);
  const double t2 = theta * theta, s = std::tan(theta / 2);
  const double poly = 1 + t2 * (c.k1 + t2 * (c.k2 + t2 * (c.k3 + t2 * c.k4)));
  const double dpoly = theta * (2 * c.k1 + t2 * (4 * c.k2 + t2 * (6 * c.k3 + t2 * 8 * c.k4)));
  return (1 + s * s) * poly + 2 * s * dpoly;
}

}  // namespace

std::optional<Eigen::Vector2d> CameraModel::Project(const Eigen::Vector3d& p) const {
  if (fisheye()) {
    const double r = std::hypot(p.x(), p.y());
    const double theta = std::atan2(r, p.z());
    if (theta >= max_angle) return std::nullopt;
    if (r == 0) return Eigen::Vector2d(cx, cy);
    const double td = FisheyeRadius(*this, theta);
    const double scale = td / r;
    return Eigen::Vector2d(fx * p.x() * scale + cx, fy * p.y() * scale + cy);
  }
  if (p.z() <= 0) return std::nullopt;
  Eigen::Vector2d n(p.x() / p.z(), p.y() / p.z());
  if (distortion == Distortion::kBrownConrady) n = Distort(*this, n);
  return Eigen::Vector2d(fx * n.x() + cx, fy * n.y() + cy);
}

std::optional<Eigen::Vector3d> CameraModel::Unproject(const Eigen::Vector2d& pixel) const {
  const Eigen::Vector2d d((pixel.x() - cx) / fx, (pixel.y() - cy) / fy);
  if (distortion == Distortion::kNone) return Eigen::Vector3d(d.x(), d.y(), 1.0);
  if (fisheye()) {
    const double td = d.norm();
    if (td == 0) return Eigen::Vector3d(0, 0, 1);
    double theta = distortion == Distortion::kKannalaBrandt ? td : 2 * std::atan(td / 2);
    for (int i = 0; i < 50; ++i) {
      const double f = FisheyeRadius(*this, theta) - td, df = FisheyeDerivative(*this, theta);
      if (df <= 0) return std::nullopt;  // past the fold of the model
      const double step = f / df;
      theta -= step;
      if (theta < 0 || theta >= max_angle) return std::nullopt;
      if (std::abs(step) < 1e-15) break;
    }
    if (std::abs(FisheyeRadius(*this, theta) - td) > 1e-12) return std::nullopt;
    const double s = std::sin(theta) / td;
    return Eigen::Vector3d(d.x() * s, d.y() * s, std::cos(theta));
  }
  // Brown–Conrady: Newton on the normalised point, started at the distorted one.
  Eigen::Vector2d n = d;
  for (int i = 0; i < 60; ++i) {
    const Eigen::Vector2d f = Distort(*this, n) - d;
    const Eigen::Matrix2d j = DistortJacobian(*this, n);
    if (j.determinant() <= 0) return std::nullopt;  // past the fold
    const Eigen::Vector2d step = j.inverse() * f;
    n -= step;
    if (!n.allFinite() || n.norm() > 20) return std::nullopt;
    if (step.norm() < 1e-15) break;
  }
  if ((Distort(*this, n) - d).norm() > 1e-12 || DistortJacobian(*this, n).determinant() <= 0) {
    return std::nullopt;
  }
  return Eigen::Vector3d(n.x(), n.y(), 1.0);
}

void CameraModel::Validate(const std::string& source) const {
  if (width < 8 || height < 8 || width > 20000 || height > 20000) {
    throw InputError(source + ": camera width and height must be 8..20000 px, got " +
                     std::to_string(width) + " x " + std::to_string(height));
  }
  for (double v : {fx, fy}) {
    if (!(std::isfinite(v) && v > 0))
      throw InputError(source + ": camera fx and fy must be positive");
  }
  for (double v : {cx, cy, k1, k2, k3, k4, p1, p2}) {
    if (!std::isfinite(v)) throw InputError(source + ": camera parameters must be finite numbers");
  }
  if (!(max_angle > 0 && max_angle <= 120 * M_PI / 180)) {
    throw InputError(source + ": camera max_angle_deg must be in (0, 120]");
  }
}

}  // namespace orthocal::sim
