#include "orthocal/sim/paper_sensor.h"

namespace orthocal::sim {

Eigen::Vector3d PaperSensorRegularPart(const Eigen::Vector3d& x) {
  const double x1 = x[0], x2 = x[1], x3 = x[2];
  return Eigen::Vector3d((x1 + 0.36 * x1 * x2 * x2) * (1.0 + 0.1 * x3),
                         (x2 + 0.36 * x1 * x1 * x2) * (1.0 + 0.1 * x3),
                         x3 * (1.0 - 0.18 * (x1 * x1 + x2 * x2)));
}

Eigen::MatrixXd PaperSensorRegularParts(const Eigen::MatrixXd& x) {
  Eigen::MatrixXd y(x.rows(), 3);
  for (Eigen::Index n = 0; n < x.rows(); ++n) {
    y.row(n) = PaperSensorRegularPart(x.row(n).transpose()).transpose();
  }
  return y;
}

Eigen::MatrixXd PaperLattice() {
  Eigen::MatrixXd x(75, 3);
  int n = 0;
  for (int i3 = 0; i3 < 3; ++i3) {
    for (int i2 = 0; i2 < 5; ++i2) {
      for (int i1 = 0; i1 < 5; ++i1) {
        x.row(n++) << -1.0 + 0.5 * i1, -1.0 + 0.5 * i2, 0.5 * i3;
      }
    }
  }
  return x;
}

ExponentSet PaperExponents() { return ExponentSet::Tensor({2, 2, 1}); }

Eigen::MatrixXd PaperTrueCoefficients() {
  const ExponentSet e = PaperExponents();
  Eigen::MatrixXd a = Eigen::MatrixXd::Zero(e.size(), 3);
  auto at = [&](int i1, int i2, int i3) { return *e.Find({i1, i2, i3}); };
  // y1 = x1 + 0.36 x1 x2² + 0.1 x1 x3 + 0.036 x1 x2² x3
  a(at(1, 0, 0), 0) = 1.0;
  a(at(1, 2, 0), 0) = 0.36;
  a(at(1, 0, 1), 0) = 0.1;
  a(at(1, 2, 1), 0) = 0.036;
  // y2 = x2 + 0.36 x1² x2 + 0.1 x2 x3 + 0.036 x1² x2 x3
  a(at(0, 1, 0), 1) = 1.0;
  a(at(2, 1, 0), 1) = 0.36;
  a(at(0, 1, 1), 1) = 0.1;
  a(at(2, 1, 1), 1) = 0.036;
  // y3 = x3 − 0.18 x1² x3 − 0.18 x2² x3
  a(at(0, 0, 1), 2) = 1.0;
  a(at(2, 0, 1), 2) = -0.18;
  a(at(0, 2, 1), 2) = -0.18;
  return a;
}

}  // namespace orthocal::sim
