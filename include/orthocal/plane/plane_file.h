#pragma once
// A plane calibration as the plane model (model/plane_model.h) and its calib.json
// (model/calibration_file.h, docs/formats.md).
//
//   std::string text = plane::ToJson(calibration);               // write
//   model::PlaneModel m = model::LoadPlaneCalibration(path);      // read
//   m.Forward(Eigen::Vector3d(bx, by, level));                   // pixel_x, pixel_y, intensity

#include <string>

#include "orthocal/model/plane_model.h"
#include "orthocal/plane/calibration.h"

namespace orthocal::plane {

// The model of a calibration: its maps, statistics, domain and outliers.
model::PlaneModel ModelOf(const Calibration& calibration);
// calib.json version 1 of a calibration: model::ToJson(ModelOf(calibration)).
std::string ToJson(const Calibration& calibration);

}  // namespace orthocal::plane
