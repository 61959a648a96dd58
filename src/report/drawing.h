#pragma once
// What the reports' figures share: colours and the arrow scale. Private to the report module.

#include <cmath>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

namespace orthocal::report {

inline const cv::Scalar kInk(40, 40, 40), kGrid(200, 200, 200), kBlue(180, 90, 20),
    kRed(30, 30, 200), kGreen(60, 160, 40), kShade(235, 235, 235);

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

// An image named in a manifest (or a corner file), resolved against the manifest's folder.
std::string ImagePath(const std::string& image, const std::string& manifest);
// The image at `path`, 240 px wide and in colour, with `corners` (its pixels, OpenCV's convention)
// dotted; empty when the image cannot be read.
cv::Mat Thumbnail(const std::string& path, const std::vector<cv::Point2d>& corners);

}  // namespace orthocal::report
