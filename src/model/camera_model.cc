#include "orthocal/model/camera_model.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <Eigen/Geometry>
#include <Eigen/LU>

namespace orthocal::model {

std::string CoreName(CoreProjection core) {
  switch (core) {
    case CoreProjection::kPinhole:
      return "pinhole";
    case CoreProjection::kEquidistant:
      return "equidistant";
    case CoreProjection::kStereographic:
      return "stereographic";
  }
  return "stereographic";
}

std::optional<CoreProjection> CoreFromName(const std::string& name) {
  for (CoreProjection c :
       {CoreProjection::kPinhole, CoreProjection::kEquidistant, CoreProjection::kStereographic}) {
    if (CoreName(c) == name) return c;
  }
  return std::nullopt;
}

double CoreMaxAngle(CoreProjection core) {
  return core == CoreProjection::kPinhole ? M_PI / 2 : M_PI;
}

Eigen::Vector2d CoreFromPoint(CoreProjection core, const Eigen::Vector3d& p,
                              Eigen::Matrix<double, 2, 3>* jacobian) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  switch (core) {
    case CoreProjection::kStereographic:
      return Stereographic(p, jacobian);
    case CoreProjection::kPinhole: {
      if (!(p.z() > 0)) {
        if (jacobian) jacobian->setConstant(nan);
        return Eigen::Vector2d(nan, nan);
      }
      const double iz = 1.0 / p.z();
      if (jacobian) *jacobian << iz, 0, -p.x() * iz * iz, 0, iz, -p.y() * iz * iz;
      return Eigen::Vector2d(p.x() * iz, p.y() * iz);
    }
    case CoreProjection::kEquidistant: {
      // u = s (x, y), s = θ / r, θ = atan2(r, z).
      const double r2 = p.x() * p.x() + p.y() * p.y(), r = std::sqrt(r2);
      const double rho2 = r2 + p.z() * p.z();
      if (!(rho2 > 0)) {
        if (jacobian) jacobian->setConstant(nan);
        return Eigen::Vector2d(nan, nan);
      }
      double s, ds_dr_over_r, ds_dz;  // ∂s/∂x = x · ds_dr_over_r
      if (r < 1e-4 * std::abs(p.z()) && p.z() > 0) {
        // Near the axis, s = 1/z − r²/(3z³) + …
        const double z = p.z();
        s = 1.0 / z - r2 / (3 * z * z * z);
        ds_dr_over_r = -2.0 / (3 * z * z * z);
        ds_dz = -1.0 / rho2;
      } else {
        const double theta = std::atan2(r, p.z());
        s = theta / r;
        ds_dr_over_r = (p.z() / rho2 - s) / r2;
        ds_dz = -1.0 / rho2;
      }
      if (jacobian) {
        (*jacobian)(0, 0) = s + p.x() * p.x() * ds_dr_over_r;
        (*jacobian)(0, 1) = p.x() * p.y() * ds_dr_over_r;
        (*jacobian)(0, 2) = p.x() * ds_dz;
        (*jacobian)(1, 0) = p.y() * p.x() * ds_dr_over_r;
        (*jacobian)(1, 1) = s + p.y() * p.y() * ds_dr_over_r;
        (*jacobian)(1, 2) = p.y() * ds_dz;
      }
      return Eigen::Vector2d(s * p.x(), s * p.y());
    }
  }
  return Eigen::Vector2d(nan, nan);
}

Eigen::Vector3d CoreRay(CoreProjection core, const Eigen::Vector2d& u) {
  switch (core) {
    case CoreProjection::kStereographic:
      return StereographicRay(u);
    case CoreProjection::kPinhole:
      return Eigen::Vector3d(u.x(), u.y(), 1.0).normalized();
    case CoreProjection::kEquidistant: {
      const double theta = u.norm();
      if (theta == 0) return Eigen::Vector3d(0, 0, 1);
      const double s = std::sin(theta) / theta;
      return Eigen::Vector3d(s * u.x(), s * u.y(), std::cos(theta));
    }
  }
  return StereographicRay(u);
}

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

namespace {

// Scratch for one evaluation, on the stack for the usual sizes.
class Scratch {
 public:
  explicit Scratch(int size)
      : data_(size <= kSmall ? small_ : (large_.resize(static_cast<size_t>(size)), large_.data())) {
  }
  double* data() { return data_; }

 private:
  static constexpr int kSmall = 1024;
  double small_[kSmall];
  std::vector<double> large_;
  double* data_;
};

double EvaluateOne(const PolynomialMap& map, const double* x) {
  Scratch scratch(map.scratch_size());
  double y = 0;
  map.Evaluate(x, &y, scratch.data());
  return y;
}

}  // namespace

Eigen::Vector2d CameraModel::Forward(const Eigen::Vector2d& u, double level,
                                     Eigen::Matrix2d* jacobian) const {
  const double x[3] = {u.x(), u.y(), level};
  Eigen::Vector2d pixel;
  if (!jacobian) {
    for (int k = 0; k < 2; ++k) pixel[k] = EvaluateOne(forward[static_cast<size_t>(k)].map, x);
    return pixel;
  }
  for (int k = 0; k < 2; ++k) {
    const PolynomialMap& map = forward[static_cast<size_t>(k)].map;
    Scratch scratch(map.jacobian_scratch_size());
    double value = 0, gradient[3];
    map.EvaluateWithJacobian(x, &value, gradient, scratch.data());
    pixel[k] = value;
    (*jacobian)(k, 0) = gradient[0];
    (*jacobian)(k, 1) = gradient[1];
  }
  return pixel;
}

Eigen::Vector2d CameraModel::InverseApprox(const Eigen::Vector2d& pixel, double level) const {
  const double y[3] = {pixel.x(), pixel.y(), level};
  return Eigen::Vector2d(EvaluateOne(inverse[0].map, y), EvaluateOne(inverse[1].map, y));
}

std::optional<Eigen::Vector2d> CameraModel::Project(const Eigen::Vector3d& p, double level) const {
  if (!p.allFinite() || !(p.norm() > 0)) return std::nullopt;
  if (!(std::atan2(std::hypot(p.x(), p.y()), p.z()) < CoreMaxAngle(core))) return std::nullopt;
  const Eigen::Vector2d u = CoreFromPoint(core, p);
  if (!u.allFinite()) return std::nullopt;
  return Forward(u, level);
}

std::optional<Eigen::Vector2d> CameraModel::UnprojectToU(const Eigen::Vector2d& pixel,
                                                         double level) const {
  if (!pixel.allFinite() || !std::isfinite(level)) return std::nullopt;
  // Newton from Q; a step that does not reduce the residual is halved (Q extrapolates poorly
  // beyond the views, and a full step from a poor start can overshoot).
  Eigen::Vector2d u = InverseApprox(pixel, level);
  Eigen::Matrix2d j;
  Eigen::Vector2d r = Forward(u, level, &j) - pixel;
  for (int step = 0; step < 30; ++step) {
    if (!r.allFinite()) return std::nullopt;
    if (r.norm() < 1e-9) return u;
    if (!(std::abs(j.determinant()) > 1e-300)) return std::nullopt;
    const Eigen::Vector2d delta = j.inverse() * r;
    double t = 1.0;
    for (int half = 0; half < 12; ++half, t *= 0.5) {
      Eigen::Matrix2d jn;
      const Eigen::Vector2d un = u - t * delta;
      const Eigen::Vector2d rn = Forward(un, level, &jn) - pixel;
      if (rn.allFinite() && rn.norm() < r.norm()) {
        u = un, r = rn, j = jn;
        break;
      }
      if (half == 11) return r.norm() < 1e-9 ? std::optional<Eigen::Vector2d>(u) : std::nullopt;
    }
  }
  if (r.norm() < 1e-9) return u;
  return std::nullopt;
}

std::optional<Eigen::Vector3d> CameraModel::Unproject(const Eigen::Vector2d& pixel,
                                                      double level) const {
  const auto u = UnprojectToU(pixel, level);
  if (!u) return std::nullopt;
  if (core == CoreProjection::kEquidistant && !(u->norm() < M_PI)) return std::nullopt;
  return CoreRay(core, *u);
}

double CameraModel::Level(const Eigen::Vector2d& pixel, double intensity) const {
  const double x[3] = {pixel.x(), pixel.y(), intensity};
  return EvaluateOne(photometry->level.map, x);
}

std::optional<double> CameraModel::Intensity(const Eigen::Vector2d& pixel, double level) const {
  const double x[3] = {pixel.x(), pixel.y(), level};
  double intensity = EvaluateOne(photometry->intensity.map, x);
  const PolynomialMap& map = photometry->level.map;
  Scratch scratch(map.jacobian_scratch_size());
  for (int step = 0; step < 20; ++step) {
    const double y[3] = {pixel.x(), pixel.y(), intensity};
    double value = 0, gradient[3];
    map.EvaluateWithJacobian(y, &value, gradient, scratch.data());
    const double r = value - level;
    if (std::abs(r) < 1e-12 * std::max(1.0, std::abs(level))) return intensity;
    if (!(std::abs(gradient[2]) > 0) || !std::isfinite(r)) return std::nullopt;
    intensity -= r / gradient[2];
  }
  return std::nullopt;
}

bool CameraModel::Covered(const Eigen::Vector2d& pixel) const {
  for (const CameraView& v : views) {
    if (!v.excluded && InsideConvexPolygon(v.hull, pixel)) return true;
  }
  return false;
}

CoverageIndex::CoverageIndex(std::vector<std::vector<Eigen::Vector2d>> hulls)
    : hulls_(std::move(hulls)) {
  for (const std::vector<Eigen::Vector2d>& h : hulls_) {
    Eigen::Vector4d box(
        std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity(),
        -std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity());
    for (const Eigen::Vector2d& p : h)
      box << std::min(box[0], p.x()), std::min(box[1], p.y()), std::max(box[2], p.x()),
          std::max(box[3], p.y());
    boxes_.push_back(box);
  }
}

CoverageIndex CoverageIndex::OfViews(const std::vector<CameraView>& views) {
  std::vector<std::vector<Eigen::Vector2d>> hulls;
  for (const CameraView& v : views) {
    if (!v.excluded) hulls.push_back(v.hull);
  }
  return CoverageIndex(std::move(hulls));
}

bool CoverageIndex::Inside(const Eigen::Vector2d& p) const {
  for (size_t i = 0; i < hulls_.size(); ++i) {
    const Eigen::Vector4d& b = boxes_[i];
    if (p.x() < b[0] || p.y() < b[1] || p.x() > b[2] || p.y() > b[3]) continue;
    if (InsideConvexPolygon(hulls_[i], p)) return true;
  }
  return false;
}

bool InsideConvexPolygon(const std::vector<Eigen::Vector2d>& hull, const Eigen::Vector2d& point) {
  if (hull.size() < 3) return false;
  int sign = 0;
  for (size_t i = 0; i < hull.size(); ++i) {
    const Eigen::Vector2d& a = hull[i];
    const Eigen::Vector2d& b = hull[(i + 1) % hull.size()];
    const double cross =
        (b.x() - a.x()) * (point.y() - a.y()) - (b.y() - a.y()) * (point.x() - a.x());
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
