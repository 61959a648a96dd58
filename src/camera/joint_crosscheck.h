#pragma once
// The cross-check of the alternation: every pose and every coefficient of P at once (Ceres),
// from the same start, under the same gauge. Private to the camera module.

#include <string>
#include <vector>

#include "lens_problem.h"
#include "orthocal/model/camera_model.h"

namespace orthocal::camera {

struct JointCrossCheck {
  model::CameraModel model;  // `alternated` with the joint forward map, poses and view RMS
  double rms = 0, max = 0;   // |P_joint − P_alternated| over the covered frame, px
  std::string note;          // the iterations, and whether Ceres reported convergence
};

// P's gauge (P(0, level) = the principal point, ∂pixel_y/∂u1 = 0 there) and its radial rows (the
// terms beyond the total degree that are not radial are zero) as linear constraints A_k a_k = d_k
// on each component's coefficients in `shape_map`'s monomials: A_x, then A_y. d_x = (pp_x, 0…),
// d_y = (pp_y, 0, 0…). Without `with_principal_point` the rows of P(0) are left out (the axis free,
// as where radial terms find it): d_x = (0…), d_y = (0, 0…).
std::vector<Eigen::MatrixXd> GaugeRows(const PolynomialMap& shape_map, const LensShape& shape,
                                       const Gauge& gauge, bool with_principal_point = true);

// The joint refinement of the shape's P from the start poses (`start`, one per view) and the P
// fitted at them, keeping the gauge (P(0, level) = the principal point, ∂pixel_y/∂u1 = 0 there)
// and the radial rows as an affine-subspace manifold; compared with the alternation's model
// `alternated` over a grid of its covered frame. The views give the used corners.
JointCrossCheck CrossCheckJointly(const std::vector<BoardView>& views,
                                  const std::vector<model::ViewPose>& start, const LensShape& shape,
                                  const Gauge& gauge, double q,
                                  const model::CameraModel& alternated);

}  // namespace orthocal::camera
