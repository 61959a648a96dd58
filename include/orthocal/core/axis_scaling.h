#pragma once
// Per-axis affine scaling of inputs to [-1, 1]: t_j = (x_j − center_j) / half_range_j.
//
// Every polynomial orthocal fits is a polynomial in t, not in x, and stores its scaling: on
// [-1, 1] the monomials up to degree 8 or so stay well conditioned, whatever the units of x
// (metres, pixels, DN). An axis with a single value has half_range 1, so t_j = x_j − center_j.

#include <Eigen/Core>

namespace orthocal {

class AxisScaling {
 public:
  AxisScaling() = default;
  // Identity scaling for `dims` axes.
  static AxisScaling Identity(int dims);
  // Maps [lo_j, hi_j] onto [-1, 1]. Throws InputError for non-finite bounds or hi < lo.
  static AxisScaling FromBounds(const Eigen::VectorXd& lo, const Eigen::VectorXd& hi);
  // The bounding box of the points (one point per row). Throws InputError for no points or
  // non-finite coordinates.
  static AxisScaling FromPoints(const Eigen::MatrixXd& points);
  // From stored values, as read from a calibration file. Throws InputError for a half range
  // that is not finite and positive.
  static AxisScaling FromCenterAndHalfRange(const Eigen::VectorXd& center,
                                            const Eigen::VectorXd& half_range);

  int dims() const { return static_cast<int>(center_.size()); }
  const Eigen::VectorXd& center() const { return center_; }
  const Eigen::VectorXd& half_range() const { return half_range_; }

  double ToUnit(int axis, double x) const { return (x - center_[axis]) / half_range_[axis]; }
  double FromUnit(int axis, double t) const { return center_[axis] + half_range_[axis] * t; }
  Eigen::VectorXd ToUnit(const Eigen::VectorXd& x) const;
  Eigen::VectorXd FromUnit(const Eigen::VectorXd& t) const;

 private:
  Eigen::VectorXd center_;
  Eigen::VectorXd half_range_;
};

}  // namespace orthocal
