#pragma once
// calib.json for a plane calibration: the fitted maps of calib::Calibrate as the plane model
// (model/plane_model.h) and its file (model/calibration_file.h, docs/formats.md).
//
//   std::string text = calib::ToJson(calibration);         // write
//   calib::CalibrationModel m = calib::LoadCalibration(path);
//   m.Forward(Eigen::Vector3d(bx, by, level));               // pixel_x, pixel_y, intensity

#include <string>

#include "orthocal/calib/calibration.h"
#include "orthocal/model/calibration_file.h"
#include "orthocal/model/plane_model.h"

namespace orthocal::calib {

// The plane model, as the model module holds it (formerly declared here).
using CalibrationModel = model::PlaneModel;
using model::ModelComponent;

// The model of a calibration: its maps, statistics, domain and outliers.
CalibrationModel ModelOf(const Calibration& calibration);
// calib.json version 1 of a calibration: model::ToJson(ModelOf(calibration)).
std::string ToJson(const Calibration& calibration);
// A plane calibration file (model::LoadPlaneCalibration).
inline CalibrationModel LoadCalibration(const std::string& path) {
  return model::LoadPlaneCalibration(path);
}

}  // namespace orthocal::calib
