#include "orthocal/core/axis_scaling.h"

#include <cmath>
#include <string>

#include "orthocal/core/error.h"

namespace orthocal {

AxisScaling AxisScaling::Identity(int dims) {
  AxisScaling s;
  s.center_ = Eigen::VectorXd::Zero(dims);
  s.half_range_ = Eigen::VectorXd::Ones(dims);
  return s;
}

AxisScaling AxisScaling::FromBounds(const Eigen::VectorXd& lo, const Eigen::VectorXd& hi) {
  if (lo.size() != hi.size() || lo.size() == 0) {
    throw InputError("axis scaling: lower and upper bounds must have the same, non-zero length");
  }
  AxisScaling s;
  s.center_.resize(lo.size());
  s.half_range_.resize(lo.size());
  for (Eigen::Index j = 0; j < lo.size(); ++j) {
    if (!std::isfinite(lo[j]) || !std::isfinite(hi[j]) || hi[j] < lo[j]) {
      throw InputError("axis scaling: axis " + std::to_string(j + 1) +
                       " needs finite bounds with lower <= upper");
    }
    s.center_[j] = 0.5 * (lo[j] + hi[j]);
    const double half = 0.5 * (hi[j] - lo[j]);
    s.half_range_[j] = half > 0.0 ? half : 1.0;
  }
  return s;
}

AxisScaling AxisScaling::FromPoints(const Eigen::MatrixXd& points) {
  if (points.rows() == 0 || points.cols() == 0) {
    throw InputError("axis scaling: no points to take the ranges from");
  }
  if (!points.allFinite()) throw InputError("axis scaling: the points have non-finite coordinates");
  return FromBounds(points.colwise().minCoeff().transpose(),
                    points.colwise().maxCoeff().transpose());
}

AxisScaling AxisScaling::FromCenterAndHalfRange(const Eigen::VectorXd& center,
                                                const Eigen::VectorXd& half_range) {
  if (center.size() != half_range.size() || center.size() == 0) {
    throw InputError("axis scaling: center and half_range must have the same, non-zero length");
  }
  for (Eigen::Index j = 0; j < center.size(); ++j) {
    if (!std::isfinite(center[j]) || !std::isfinite(half_range[j]) || !(half_range[j] > 0.0)) {
      throw InputError("axis scaling: axis " + std::to_string(j + 1) +
                       " needs a finite center and a finite, positive half_range");
    }
  }
  AxisScaling s;
  s.center_ = center;
  s.half_range_ = half_range;
  return s;
}

Eigen::VectorXd AxisScaling::ToUnit(const Eigen::VectorXd& x) const {
  return (x - center_).cwiseQuotient(half_range_);
}

Eigen::VectorXd AxisScaling::FromUnit(const Eigen::VectorXd& t) const {
  return center_ + half_range_.cwiseProduct(t);
}

}  // namespace orthocal
