#include "orthocal/sim/ground_truth.h"

#include <cmath>

#include <Eigen/Geometry>
#include <Eigen/LU>

#include "orthocal/sim/paper_sensor.h"
#include "orthocal/target/board_geometry.h"

namespace orthocal::sim {

CameraTruth::CameraTruth(const Scene& scene) : scene_(scene) {
  const target::BoardGeometry board(scene.target);
  const double deg = M_PI / 180.0;
  // A frontal, upright board: board x → camera x, board y → −camera y, board normal → −z.
  const Eigen::Matrix3d frontal = Eigen::Vector3d(1, -1, -1).asDiagonal();
  const Eigen::Matrix3d tilt =
      (Eigen::AngleAxisd(scene.rotation_deg.z() * deg, Eigen::Vector3d::UnitZ()) *
       Eigen::AngleAxisd(scene.rotation_deg.y() * deg, Eigen::Vector3d::UnitY()) *
       Eigen::AngleAxisd(scene.rotation_deg.x() * deg, Eigen::Vector3d::UnitX()))
          .toRotationMatrix();
  rotation_ = tilt * frontal;
  const double width = board.x_values().back() - board.x_values().front();
  const Eigen::Vector3d centre(0.5 * (board.x_values().front() + board.x_values().back()),
                               0.5 * (board.y_values().front() + board.y_values().back()), 0.0);
  double distance = scene.distance;
  if (distance <= 0) distance = scene.camera.fx * width / (0.7 * scene.camera.width);
  translation_ = Eigen::Vector3d(scene.offset.x(), scene.offset.y(), distance) - rotation_ * centre;
  // A rig's camera sees the board through its extrinsics.
  translation_ = scene.rig_rotation * translation_ + scene.rig_translation;
  rotation_ = scene.rig_rotation * rotation_;
  vignetting_center_ =
      scene.vignetting_center_set
          ? scene.vignetting_center
          : Eigen::Vector2d((scene.camera.width - 1) / 2.0, (scene.camera.height - 1) / 2.0);
  vignetting_radius_ = 0.5 * std::hypot(scene.camera.width, scene.camera.height);
}

std::optional<Eigen::Vector2d> CameraTruth::PixelOfBoard(const Eigen::Vector2d& board,
                                                         double level) const {
  const Eigen::Vector3d p = rotation_ * Eigen::Vector3d(board.x(), board.y(), 0.0) + translation_;
  const auto pixel = scene_.camera.Project(p);
  if (!pixel) return std::nullopt;
  return *pixel + scene_.shift_per_level * level;
}

std::optional<Eigen::Vector2d> CameraTruth::BoardOfPixel(const Eigen::Vector2d& pixel,
                                                         double level) const {
  const auto ray = scene_.camera.Unproject(pixel - scene_.shift_per_level * level);
  if (!ray) return std::nullopt;
  const Eigen::Vector3d normal = rotation_.col(2);
  const double denominator = normal.dot(*ray);
  if (std::abs(denominator) < 1e-15) return std::nullopt;
  const double lambda = normal.dot(translation_) / denominator;
  if (lambda <= 0) return std::nullopt;
  const Eigen::Vector3d board = rotation_.transpose() * (lambda * *ray - translation_);
  return Eigen::Vector2d(board.x(), board.y());
}

double CameraTruth::Vignetting(const Eigen::Vector2d& pixel) const {
  const double rho2 =
      (pixel - vignetting_center_).squaredNorm() / (vignetting_radius_ * vignetting_radius_);
  return std::max(0.0, 1.0 + rho2 * (scene_.v2 + rho2 * (scene_.v4 + rho2 * scene_.v6)));
}

namespace {
double ResponseShape(const Scene& s, double e) {
  e = std::max(e, 0.0);
  if (s.response == "gamma") return std::pow(e, 1.0 / s.gamma);
  double f = 0.0, power = e;
  for (double c : s.polynomial) {
    f += c * power;
    power *= e;
  }
  return f;
}
}  // namespace

double CameraTruth::Response(double radiance) const {
  const double dn = scene_.dark + scene_.gain * ResponseShape(scene_, radiance);
  return std::clamp(dn, 0.0, scene_.saturation);
}

std::optional<double> CameraTruth::InverseResponse(double dn) const {
  if (!(dn >= scene_.dark) || dn >= scene_.saturation) return std::nullopt;
  const double f = (dn - scene_.dark) / scene_.gain;
  if (scene_.response == "gamma") return std::pow(f, scene_.gamma);
  // A monotone polynomial: bisection on [0, 16], then it is exact to rounding.
  double lo = 0.0, hi = 16.0;
  if (ResponseShape(scene_, hi) < f) return std::nullopt;
  for (int i = 0; i < 200 && hi - lo > 1e-16 * hi; ++i) {
    const double mid = 0.5 * (lo + hi);
    (ResponseShape(scene_, mid) < f ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

std::optional<Eigen::Vector3d> CameraTruth::Forward(const Eigen::Vector3d& x) const {
  const auto pixel = PixelOfBoard(x.head<2>(), x.z());
  if (!pixel) return std::nullopt;
  return Eigen::Vector3d(pixel->x(), pixel->y(), Response(x.z() * Vignetting(*pixel)));
}

std::optional<Eigen::Vector3d> CameraTruth::Inverse(const Eigen::Vector3d& z) const {
  const auto radiance = InverseResponse(z.z());
  const double v = Vignetting(z.head<2>());
  if (!radiance || v <= 0) return std::nullopt;
  const double level = *radiance / v;
  const auto board = BoardOfPixel(z.head<2>(), level);
  if (!board) return std::nullopt;
  return Eigen::Vector3d(board->x(), board->y(), level);
}

std::optional<Eigen::Vector3d> PaperSensorTruth::Forward(const Eigen::Vector3d& x) const {
  return PaperSensorRegularPart(x);
}

std::optional<Eigen::Vector3d> PaperSensorTruth::Inverse(const Eigen::Vector3d& z) const {
  Eigen::Vector3d x = z;
  for (int i = 0; i < 100; ++i) {
    const Eigen::Vector3d f = PaperSensorRegularPart(x) - z;
    if (f.norm() < 1e-15) break;
    Eigen::Matrix3d j;
    for (int k = 0; k < 3; ++k) {
      Eigen::Vector3d h = Eigen::Vector3d::Zero();
      h[k] = 1e-6;
      j.col(k) = (PaperSensorRegularPart(x + h) - PaperSensorRegularPart(x - h)) / 2e-6;
    }
    if (std::abs(j.determinant()) < 1e-12) return std::nullopt;
    x -= j.inverse() * f;
  }
  if ((PaperSensorRegularPart(x) - z).norm() > 1e-12) return std::nullopt;
  return x;
}

std::unique_ptr<GroundTruth> MakeGroundTruth(const Scene& scene) {
  if (scene.type == "paper_sensor") return std::make_unique<PaperSensorTruth>();
  return std::make_unique<CameraTruth>(scene);
}

}  // namespace orthocal::sim
