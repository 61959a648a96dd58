#pragma once
// The affine subspace {a : A a = d} as a Ceres manifold: how the joint refinements keep a lens's
// gauge and radial rows while its coefficients move. Private to the camera module (it includes
// Ceres).

#include <Eigen/Core>
#include <Eigen/QR>
#include <ceres/manifold.h>

namespace orthocal::camera {

// {a : A a = d}: a = a0 + N δ with N an orthonormal basis of A's null space.
class AffineSubspace final : public ceres::Manifold {
 public:
  explicit AffineSubspace(const Eigen::MatrixXd& a) {
    const int m = static_cast<int>(a.cols());
    if (a.rows() == 0) {
      null_ = Eigen::MatrixXd::Identity(m, m);
      return;
    }
    Eigen::HouseholderQR<Eigen::MatrixXd> qr(a.transpose());
    const Eigen::MatrixXd q = qr.householderQ() * Eigen::MatrixXd::Identity(m, m);
    null_ = q.rightCols(m - a.rows());
  }
  int AmbientSize() const override { return static_cast<int>(null_.rows()); }
  int TangentSize() const override { return static_cast<int>(null_.cols()); }
  bool Plus(const double* x, const double* delta, double* x_plus_delta) const override {
    Eigen::Map<Eigen::VectorXd>(x_plus_delta, AmbientSize()) =
        Eigen::Map<const Eigen::VectorXd>(x, AmbientSize()) +
        null_ * Eigen::Map<const Eigen::VectorXd>(delta, TangentSize());
    return true;
  }
  bool PlusJacobian(const double*, double* jacobian) const override {
    Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(
        jacobian, AmbientSize(), TangentSize()) = null_;
    return true;
  }
  bool Minus(const double* y, const double* x, double* y_minus_x) const override {
    Eigen::Map<Eigen::VectorXd>(y_minus_x, TangentSize()) =
        null_.transpose() * (Eigen::Map<const Eigen::VectorXd>(y, AmbientSize()) -
                             Eigen::Map<const Eigen::VectorXd>(x, AmbientSize()));
    return true;
  }
  bool MinusJacobian(const double*, double* jacobian) const override {
    Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(
        jacobian, TangentSize(), AmbientSize()) = null_.transpose();
    return true;
  }

 private:
  Eigen::MatrixXd null_;
};

}  // namespace orthocal::camera
