#include "orthocal/correct/stereo_rectify.h"

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "orthocal/core/error.h"

namespace orthocal::correct {

PairRectification RectifyPair(const model::RigModel& rig, size_t a, size_t b,
                              std::optional<cv::Size> size) {
  if (a >= rig.cameras.size() || b >= rig.cameras.size() || a == b)
    throw InputError("a stereo pair needs two different cameras of the rig");
  const model::ViewPose ab = rig.Between(a, b);  // p_b = R p_a + t
  const Eigen::Matrix3d r = ab.RotationMatrix();
  const Eigen::Vector3d centre_b = -(r.transpose() * ab.translation);  // in a's frame
  PairRectification out;
  out.a = a, out.b = b;
  out.baseline = centre_b.norm();
  if (!(out.baseline > 0))
    throw InputError("cameras " + rig.cameras[a].id + " and " + rig.cameras[b].id +
                     " are at one place: a pair with no baseline cannot be rectified");
  const Eigen::Vector3d x = centre_b / out.baseline;
  const Eigen::Vector3d mean_axis = Eigen::Vector3d::UnitZ() + r.transpose().col(2);
  Eigen::Vector3d z = mean_axis - x * x.dot(mean_axis);
  z.normalize();
  const Eigen::Vector3d y = z.cross(x);
  out.rect_from_a.row(0) = x.transpose();
  out.rect_from_a.row(1) = y.transpose();
  out.rect_from_a.row(2) = z.transpose();
  out.rect_from_b = out.rect_from_a * r.transpose();
  const model::CameraModel& ma = rig.cameras[a].model;
  out.size = size.value_or(cv::Size(ma.width, ma.height));
  // The narrower camera's focal length at its axis.
  double f = std::numeric_limits<double>::infinity();
  for (size_t c : {a, b}) {
    const model::CameraModel& m = rig.cameras[c].model;
    Eigen::Matrix2d j;
    m.Forward(Eigen::Vector2d::Zero(), m.DefaultLevel(), &j);
    f = std::min({f, std::abs(j(0, 0)), std::abs(j(1, 1))});
  }
  // One principal point: the mean of the two axes, rectified, at the output's centre.
  const Eigen::Vector3d axis = out.rect_from_a.col(2) + out.rect_from_b.col(2);
  out.k(0, 0) = out.k(1, 1) = f;
  out.k(0, 2) = (out.size.width - 1) / 2.0 - f * axis.x() / axis.z();
  out.k(1, 2) = (out.size.height - 1) / 2.0 - f * axis.y() / axis.z();
  return out;
}

std::optional<Eigen::Vector2d> PairRectification::Rectified(const model::RigModel& rig, int side,
                                                            const Eigen::Vector2d& pixel) const {
  const model::CameraModel& m = rig.cameras[side == 0 ? a : b].model;
  const auto ray = m.Unproject(pixel, m.DefaultLevel());
  if (!ray) return std::nullopt;
  const Eigen::Vector3d p = (side == 0 ? rect_from_a : rect_from_b) * *ray;
  if (!(p.z() > 1e-9)) return std::nullopt;
  return Eigen::Vector2d(k(0, 0) * p.x() / p.z() + k(0, 2), k(1, 1) * p.y() / p.z() + k(1, 2));
}

EpipolarCheck CheckEpipolar(const model::RigModel& rig, const PairRectification& r,
                            const std::vector<Eigen::Vector2d>& pixels_a,
                            const std::vector<Eigen::Vector2d>& pixels_b) {
  EpipolarCheck c;
  double sum = 0, sum2 = 0;
  std::vector<double> abs_d;
  const model::CameraModel& ma = rig.cameras[r.a].model;
  const model::CameraModel& mb = rig.cameras[r.b].model;
  for (size_t i = 0; i < std::min(pixels_a.size(), pixels_b.size()); ++i) {
    if (!ma.Covered(pixels_a[i]) || !mb.Covered(pixels_b[i])) {
      ++c.uncovered;
      continue;
    }
    const auto pa = r.Rectified(rig, 0, pixels_a[i]);
    const auto pb = r.Rectified(rig, 1, pixels_b[i]);
    if (!pa || !pb) continue;
    const double d = pa->y() - pb->y();
    sum += d;
    sum2 += d * d;
    c.max = std::max(c.max, std::abs(d));
    abs_d.push_back(std::abs(d));
    ++c.points;
  }
  if (c.points > 0) {
    c.rms = std::sqrt(sum2 / c.points);
    c.mean = sum / c.points;
    std::nth_element(abs_d.begin(), abs_d.begin() + abs_d.size() / 2, abs_d.end());
    c.median = abs_d[abs_d.size() / 2];
  }
  return c;
}

}  // namespace orthocal::correct
