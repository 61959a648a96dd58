#include "orthocal/model/plane_model.h"

#include <limits>

namespace orthocal::model {

Eigen::Vector3d PlaneModel::Forward(const Eigen::Vector3d& x) const {
  Eigen::Vector3d z(0, 0, 0);
  for (size_t i = 0; i < forward.size() && i < 3; ++i)
    z[static_cast<Eigen::Index>(i)] = forward[i].map.Evaluate(x)[0];
  return z;
}

Eigen::Vector3d PlaneModel::Inverse(const Eigen::Vector3d& y) const {
  const Eigen::VectorXd in =
      inverse_inputs.size() == 3 ? Eigen::VectorXd(y) : Eigen::VectorXd(y.head(2));
  Eigen::Vector3d x(0, 0, std::numeric_limits<double>::quiet_NaN());
  for (size_t i = 0; i < inverse.size() && i < 3; ++i)
    x[static_cast<Eigen::Index>(i)] = inverse[i].map.Evaluate(in)[0];
  return x;
}

bool PlaneModel::InBoardDomain(double bx, double by, double margin) const {
  const Eigen::Vector2d pad = margin * (board_max - board_min);
  return bx >= board_min.x() - pad.x() && bx <= board_max.x() + pad.x() &&
         by >= board_min.y() - pad.y() && by <= board_max.y() + pad.y();
}

}  // namespace orthocal::model
