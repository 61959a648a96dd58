#pragma once
// What the reports' figures share: colours and the arrow scale. Private to the report module.

#include <cmath>

#include <opencv2/core.hpp>

namespace orthocal::report {

inline const cv::Scalar kInk(40, 40, 40), kGrid(200, 200, 200), kBlue(180, 90, 20), kRed(30, 30, 200),
    kGreen(60, 160, 40), kShade(235, 235, 235);

// A "nice" arrow scale: the largest 1-2-5 step with the longest arrow at most `target` px.
inline double ArrowScale(double longest, double target) {
  if (!(longest > 0)) return 1.0;
  const double raw = target / longest;
  const double decade = std::pow(10.0, std::floor(std::log10(raw)));
  for (double m : {5.0, 2.0, 1.0}) {
    if (m * decade <= raw) return m * decade;
  }
  return decade;
}

}  // namespace orthocal::report
