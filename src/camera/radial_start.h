#pragma once
// orthocal's own start for the camera calibration, in closed form and then refined, for every
// lens from a long one to a fisheye past 180°: no OpenCV. Private to the camera module.
//
//  1. Radial alignment, per view. For any lens symmetric about its axis, a corner's pixel lies
//     on the line from the centre c in the direction of its ray's (x, y): (p − c) × (x, y) = 0,
//     linear in the first two rows of [r1 r2 t] (a 2 × 3 matrix up to scale, whatever the lens
//     and however far off the axis). Orthonormality completes r1 and r2 up to the sign of their
//     third components, and the sign that puts the pixels on the rays' side fixes the rest.
//  2. The radial profile and the depths, over all views at once: the ray through a pixel at
//     radius ρ is (p − c, f(ρ)) with f a polynomial (a0 + a2 ρ² + a3 ρ³ + a4 ρ⁴), so
//     f(ρ)·|(x, y)| = ρ·(z0 + t3): linear in f's coefficients and each view's t3. Each view's
//     sign of (r31, r32) is the one that fits that profile best (its mirror tilts the board the
//     other way); f is negative past 90°.
//  3. A generic radial model fitted to it: pixel = c + diag(fx, fy) D(d(a) (x, y)/|(x, y)|),
//     d(a) = a (1 + k1 a² + k2 a⁴ + k3 a⁶ + k4 a⁸), a = θ for a fisheye and tan θ when every ray
//     is within 60° of the axis, and D Brown–Conrady's decentring (p1, p2),
//     then every pose, c, fx, fy, k and p refined at once (Ceres, a Cauchy loss so that a bad
//     corner does not bend the start). The decentring keeps a decentred lens's asymmetry out of
//     the centre, which the gauge keeps as the principal point.
//
// The centre of step 1 is the image centre; step 3 moves it.

#include <string>
#include <vector>

#include <Eigen/Core>

#include "lens_residuals.h"
#include "orthocal/model/camera_model.h"

namespace orthocal::camera {

struct RadialStart {
  Eigen::Vector2d centre = Eigen::Vector2d::Zero();  // where the axis meets the image
  double fx = 0, fy = 0;
  double k[4] = {0, 0, 0, 0};
  double p[2] = {0, 0};  // decentring
  bool pinhole = false;  // d(tan θ) rather than d(θ): every ray within 60° at the linear poses
  std::vector<model::ViewPose> poses;  // one per view
  std::vector<bool> posed;             // false for a view radial alignment could not place
  double rms = 0;                      // of the refined radial model on the corners it used, px
  double widest = 0;                   // the widest ray from the axis at the poses, radians
  int iterations = 0;                  // of the refinement
  std::string note;                    // what was done, for the calibration's notes
};

// Throws InputError when the views cannot give a start (fewer than 2 with a pose, or the linear
// steps degenerate: boards all frontal, or all on one line), and NumericalFailure when the
// refined model does not converge or stays over 3 px RMS from its corners (the caller then tries
// OpenCV's start).
RadialStart StartFromRadialModel(const std::vector<ViewCorners>& views, int width, int height);

}  // namespace orthocal::camera
