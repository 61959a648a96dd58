#include "orthocal/model/camera_model.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <Eigen/Geometry>
#include <Eigen/LU>

namespace orthocal::model {

Eigen::Vector2d Stereographic(const Eigen::Vector3d& p, Eigen::Matrix<double, 2, 3>* jacobian) {
  const double norm = p.norm();
  const double d = norm + p.z();
  const double s = 2.0 / d;
  if (jacobian) {
    // u_a = 2 p_a / d, d = |p| + z: ∂u_a/∂p_b = 2 δ_ab / d − 2 p_a (p_b/|p| + δ_bz) / d².
    Eigen::RowVector3d dd(p.x() / norm, p.y() / norm, p.z() / norm + 1.0);
    jacobian->row(0) = -2.0 * p.x() / (d * d) * dd;
    jacobian->row(1) = -2.0 * p.y() / (d * d) * dd;
    (*jacobian)(0, 0) += s;
    (*jacobian)(1, 1) += s;
  }
  return Eigen::Vector2d(s * p.x(), s * p.y());
}

Eigen::Vector3d StereographicRay(const Eigen::Vector2d& u) {
  const double q = 0.25 * u.squaredNorm();
  return Eigen::Vector3d(u.x(), u.y(), 1.0 - q) / (1.0 + q);
}

Eigen::Matrix3d ViewPose::RotationMatrix() const {
  const double angle = rotation.norm();
  if (angle == 0.0) return Eigen::Matrix3d::Identity();
  return Eigen::AngleAxisd(angle, rotation / angle).toRotationMatrix();
}

Eigen::Vector2d CameraModel::Forward(const Eigen::Vector2d& u, double level, Eigen::Matrix2d* jacobian) const {
  const double x[3] = {u.x(), u.y(), level};
  Eigen::Vector2d pixel;
  if (!jacobian) {
    for (int k = 0; k < 2; ++k) pixel[k] = forward[static_cast<size_t>(k)].map.Evaluate(Eigen::Vector3d(x[0], x[1], x[2]))[0];
    return pixel;
  }
  for (int k = 0; k < 2; ++k) {
    const PolynomialMap& map = forward[static_cast<size_t>(k)].map;
    std::vector<double> scratch(static_cast<size_t>(map.jacobian_scratch_size()));
    double value = 0, gradient[3];
    map.EvaluateWithJacobian(x, &value, gradient, scratch.data());
    pixel[k] = value;
    (*jacobian)(k, 0) = gradient[0];
    (*jacobian)(k, 1) = gradient[1];
  }
  return pixel;
}

Eigen::Vector2d CameraModel::InverseApprox(const Eigen::Vector2d& pixel, double level) const {
  const Eigen::Vector3d y(pixel.x(), pixel.y(), level);
  return Eigen::Vector2d(inverse[0].map.Evaluate(y)[0], inverse[1].map.Evaluate(y)[0]);
}

std::optional<Eigen::Vector2d> CameraModel::Project(const Eigen::Vector3d& p, double level) const {
  const double d = p.norm() + p.z();
  if (!(d > 1e-12 * p.norm()) || !p.allFinite()) return std::nullopt;
  return Forward(Stereographic(p), level);
}

std::optional<Eigen::Vector2d> CameraModel::UnprojectToU(const Eigen::Vector2d& pixel, double level) const {
  if (!pixel.allFinite() || !std::isfinite(level)) return std::nullopt;
  Eigen::Vector2d u = InverseApprox(pixel, level);
  for (int step = 0; step < 8; ++step) {
    Eigen::Matrix2d j;
    const Eigen::Vector2d r = Forward(u, level, &j) - pixel;
    if (!r.allFinite()) return std::nullopt;
    if (r.norm() < 1e-9) return u;
    const double det = j.determinant();
    if (!(std::abs(det) > 1e-300)) return std::nullopt;
    u -= j.inverse() * r;
  }
  if ((Forward(u, level) - pixel).norm() < 1e-9) return u;
  return std::nullopt;
}

std::optional<Eigen::Vector3d> CameraModel::Unproject(const Eigen::Vector2d& pixel, double level) const {
  const auto u = UnprojectToU(pixel, level);
  if (!u) return std::nullopt;
  return StereographicRay(*u);
}

bool CameraModel::Covered(const Eigen::Vector2d& pixel) const {
  for (const CameraView& v : views) {
    if (!v.excluded && InsideConvexPolygon(v.hull, pixel)) return true;
  }
  return false;
}

bool InsideConvexPolygon(const std::vector<Eigen::Vector2d>& hull, const Eigen::Vector2d& point) {
  if (hull.size() < 3) return false;
  int sign = 0;
  for (size_t i = 0; i < hull.size(); ++i) {
    const Eigen::Vector2d& a = hull[i];
    const Eigen::Vector2d& b = hull[(i + 1) % hull.size()];
    const double cross = (b.x() - a.x()) * (point.y() - a.y()) - (b.y() - a.y()) * (point.x() - a.x());
    const double scale = (b - a).norm() * (1.0 + (point - a).norm());
    if (std::abs(cross) <= 1e-12 * scale) continue;  // on this edge's line
    const int s = cross > 0 ? 1 : -1;
    if (sign == 0) sign = s;
    if (s != sign) return false;
  }
  return true;
}

std::vector<Eigen::Vector2d> ConvexHull(std::vector<Eigen::Vector2d> points) {
  std::sort(points.begin(), points.end(), [](const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
    return a.x() < b.x() || (a.x() == b.x() && a.y() < b.y());
  });
  points.erase(std::unique(points.begin(), points.end()), points.end());
  if (points.size() < 3) return points;
  auto cross = [](const Eigen::Vector2d& o, const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
    return (a.x() - o.x()) * (b.y() - o.y()) - (a.y() - o.y()) * (b.x() - o.x());
  };
  std::vector<Eigen::Vector2d> hull(2 * points.size());
  size_t k = 0;
  for (size_t i = 0; i < points.size(); ++i) {
    while (k >= 2 && cross(hull[k - 2], hull[k - 1], points[i]) <= 0) --k;
    hull[k++] = points[i];
  }
  for (size_t i = points.size() - 1, lower = k + 1; i > 0; --i) {
    while (k >= lower && cross(hull[k - 2], hull[k - 1], points[i - 1]) <= 0) --k;
    hull[k++] = points[i - 1];
  }
  hull.resize(k - 1);
  return hull;
}

}  // namespace orthocal::model
