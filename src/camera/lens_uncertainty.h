#pragma once
// The projection uncertainty of the camera fit (camera_calibration.h's ProjectionUncertainty).
// Private to the camera module.

#include <optional>
#include <vector>

#include "lens_problem.h"
#include "orthocal/camera/camera_calibration.h"

namespace orthocal::camera {

// The projection uncertainty at a converged fit (with values), for noise σ per component, from
// the coupled step's reduced system (lens_uncertainty.cc gives the covariance); nullopt when
// that system is singular.
std::optional<ProjectionUncertainty> UncertaintyOf(const std::vector<BoardView>& views,
                                                   const LensFit& fit, const Gauge& gauge, double q,
                                                   double sigma);

// The camera frame's best rotation over the covered frame into u->rotation (a grid 8 px apart,
// the same as tests/support/camera_truth.h aligns a model with the truth); then the uncertainty
// over the frame (a grid 16 px apart, for the report) into *grid, and its summary figures
// (centre, frame corners, median and max over the covered frame, the frame's orientation) into
// m->summary.
void SummariseUncertainty(ProjectionUncertainty* u, model::CameraModel* m, UncertaintyGrid* grid);

}  // namespace orthocal::camera
