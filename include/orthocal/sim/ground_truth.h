#pragma once
// Exact ground truth of a simulated sensor: the forward map x = (board x, board y, level) →
// z = (pixel x, pixel y, intensity) and its inverse, at any point. The camera simulator and the
// paper's analytic sensor (18) both implement it, so the worked example and the image pipeline
// share one path.

#include <memory>
#include <optional>

#include <Eigen/Core>

#include "orthocal/sim/scene.h"

namespace orthocal::sim {

class GroundTruth {
 public:
  virtual ~GroundTruth() = default;
  // z(x), noise-free: the regular part of the measurement.
  virtual std::optional<Eigen::Vector3d> Forward(const Eigen::Vector3d& x) const = 0;
  // x(z); nullopt outside the domain (behind the camera, past the lens model's fold, a
  // non-positive signal).
  virtual std::optional<Eigen::Vector3d> Inverse(const Eigen::Vector3d& z) const = 0;
};

// The camera scene's truth. Intensity is the expected DN of a white point of the board at that
// level: dark + gain · f(level · V(pixel)), before noise and quantisation, clipped at saturation.
class CameraTruth : public GroundTruth {
 public:
  explicit CameraTruth(const Scene& scene);
  std::optional<Eigen::Vector3d> Forward(const Eigen::Vector3d& x) const override;
  std::optional<Eigen::Vector3d> Inverse(const Eigen::Vector3d& z) const override;

  // Pieces of the model, for the renderer.
  const Scene& scene() const { return scene_; }
  std::optional<Eigen::Vector2d> PixelOfBoard(const Eigen::Vector2d& board, double level) const;
  std::optional<Eigen::Vector2d> BoardOfPixel(const Eigen::Vector2d& pixel, double level) const;
  double Vignetting(const Eigen::Vector2d& pixel) const;
  // DN for radiance E (before noise), and its inverse (nullopt at or above saturation, or at or
  // below the dark level).
  double Response(double radiance) const;
  std::optional<double> InverseResponse(double dn) const;
  const Eigen::Matrix3d& rotation() const { return rotation_; }
  const Eigen::Vector3d& translation() const { return translation_; }

 private:
  Scene scene_;
  Eigen::Matrix3d rotation_;     // camera_from_board
  Eigen::Vector3d translation_;  // board origin in the camera frame
  Eigen::Vector2d vignetting_center_;
  double vignetting_radius_ = 1.0;
};

// The paper's sensor (18); its inverse is found by Newton's method.
class PaperSensorTruth : public GroundTruth {
 public:
  std::optional<Eigen::Vector3d> Forward(const Eigen::Vector3d& x) const override;
  std::optional<Eigen::Vector3d> Inverse(const Eigen::Vector3d& z) const override;
};

std::unique_ptr<GroundTruth> MakeGroundTruth(const Scene& scene);

}  // namespace orthocal::sim
