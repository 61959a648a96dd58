#include <algorithm>
#include <cmath>

#include <Eigen/Geometry>

#include "orthocal/core/error.h"
#include "orthocal/sim/gaussian_noise.h"
#include "orthocal/sim/ground_truth.h"
#include "orthocal/sim/scene.h"
#include "orthocal/target/board_geometry.h"

namespace orthocal::sim {
namespace {

// The tilt (about x, then y, then z, degrees) from a frontal view that makes the board face the
// camera along `ray` and then tilts it by `tilt` from there.
Eigen::Vector3d TiltFacing(const Eigen::Vector3d& ray, const Eigen::Vector3d& tilt_deg) {
  const double deg = M_PI / 180.0;
  const Eigen::Matrix3d tilt = (Eigen::AngleAxisd(tilt_deg.z() * deg, Eigen::Vector3d::UnitZ()) *
                                Eigen::AngleAxisd(tilt_deg.y() * deg, Eigen::Vector3d::UnitY()) *
                                Eigen::AngleAxisd(tilt_deg.x() * deg, Eigen::Vector3d::UnitX()))
                                   .toRotationMatrix();
  const Eigen::Matrix3d m =
      Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), ray).toRotationMatrix() * tilt;
  // m = Rz(c) Ry(b) Rx(a).
  const double b = std::asin(std::clamp(-m(2, 0), -1.0, 1.0));
  return Eigen::Vector3d(std::atan2(m(2, 1), m(2, 2)), b, std::atan2(m(1, 0), m(0, 0))) / deg;
}

}  // namespace

std::vector<ScenePose> GeneratePoses(const Scene& scene, const std::string& where) {
  const PoseGenerator& g = scene.generator;
  const CameraModel& c = scene.camera;
  const target::BoardGeometry board(scene.target);
  GaussianNoise random(g.seed);
  const Eigen::Vector2d centre(0.5 * (c.width - 1), 0.5 * (c.height - 1));
  const double top = *std::max_element(scene.levels.begin(), scene.levels.end());
  std::vector<ScenePose> out;
  for (int i = 0; i < g.count; ++i) {
    // The cell of a 5 × 5 grid over the frame this view aims at, and a place in it: a cell on the
    // frame's border aims at the border itself, so that the board is pulled in only as far as it
    // must be to fit, and the views reach the edges and corners of the frame.
    const int cell = i % 25, row = cell / 5, col = cell % 5;
    auto place = [&](int k, double size) {
      const double u = random.Uniform();
      return (k == 0 ? 0.0 : k == 4 ? 1.0 : (k + u) / 5.0) * (size - 1);
    };
    const double aim_x = place(col, c.width), aim_y = place(row, c.height);
    const Eigen::Vector2d aim(aim_x, aim_y);
    const double phi = 2 * M_PI * random.Uniform();
    const double tilt = g.max_tilt_deg * std::sqrt(random.Uniform());
    const double roll = g.max_roll_deg * (2 * random.Uniform() - 1);
    double distance = g.distance_min + (g.distance_max - g.distance_min) * random.Uniform();
    bool placed = false;
    for (int attempt = 0; attempt < 80 && !placed; ++attempt) {
      // Pulled towards the centre, then (once there) moved away, up to the farthest distance.
      const double pull = std::min(1.0, 0.025 * attempt);
      if (attempt > 40) distance = std::min(g.distance_max, distance * 1.05);
      const Eigen::Vector2d target = aim + pull * (centre - aim);
      const auto ray = c.Unproject(target);
      if (!ray || ray->z() <= 0) continue;
      // The board's centre `distance` away along the ray.
      const Eigen::Vector3d centre = distance * ray->normalized();
      ScenePose p;
      p.distance = centre.z();
      p.offset = centre.head<2>();
      p.rotation_deg = Eigen::Vector3d(tilt * std::cos(phi), tilt * std::sin(phi), roll);
      if (g.face_line_of_sight) p.rotation_deg = TiltFacing(ray->normalized(), p.rotation_deg);
      Scene view = scene;
      view.views.clear();
      view.generator = PoseGenerator();
      view.distance = p.distance;
      view.rotation_deg = p.rotation_deg;
      view.offset = p.offset;
      const CameraTruth truth(view);
      int inside = 0, total = 0;
      bool visible = true;  // every corner in front of the camera, within the lens model
      for (const target::BoardCorner& k : board.corners()) {
        const auto z = truth.PixelOfBoard(Eigen::Vector2d(k.x, k.y), top);
        ++total;
        visible = visible && z.has_value();
        inside += z && z->x() >= g.margin_px && z->y() >= g.margin_px &&
                  z->x() <= c.width - 1 - g.margin_px && z->y() <= c.height - 1 - g.margin_px;
      }
      // Not seen edge-on: the line of sight to the board's centre within 70° of its normal.
      const Eigen::Vector3d centre_camera =
          truth.translation() +
          truth.rotation() *
              Eigen::Vector3d(0.5 * (board.x_values().front() + board.x_values().back()),
                              0.5 * (board.y_values().front() + board.y_values().back()), 0);
      const double facing = std::abs(centre_camera.normalized().dot(truth.rotation().col(2)));
      if (visible && facing > std::cos(70.0 * M_PI / 180.0) && inside >= g.in_view * total - 1e-9) {
        out.push_back(p);
        placed = true;
      }
    }
    if (!placed) {
      throw InputError(where + ": view " + std::to_string(i) +
                       " does not fit in the frame even at the centre and " +
                       std::to_string(distance) + " away; raise distance or lower max_tilt_deg");
    }
  }
  return out;
}

}  // namespace orthocal::sim
