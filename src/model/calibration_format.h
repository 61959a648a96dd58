#pragma once
// What calib.json's reader and writer share. Private to the model module.

namespace orthocal::model {

constexpr const char* kCalibrationFormat = "orthocal-calibration";
constexpr const char* kPixelConvention = "OpenCV: (0,0) is the centre of the top-left pixel";

}  // namespace orthocal::model
