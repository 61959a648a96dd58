#pragma once
// What the reports' figures share: colours, the arrow scale, the log-scaled plot and the
// thumbnails. Private to the report module.

#include <algorithm>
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

// A plot of positive values on a log scale against a count from 0 to `count_max`: its axes from
// (x0, y0), w px to the right and h up.
struct LogPlot {
  int x0 = 0, y0 = 0, w = 0, h = 0;
  int count_max = 1;
  double lo = 1e300, hi = -1e300;  // the range of log10 of the values

  // Widens the range to take `value` and `count`.
  void Take(double value, int count) {
    lo = std::min(lo, std::log10(value)), hi = std::max(hi, std::log10(value));
    count_max = std::max(count_max, count);
  }
  // After every Take: a range under 1e-6 decades is widened to one; draws the two axes.
  void DrawAxes(cv::Mat& m);
  // Where (count, value) is drawn.
  cv::Point At(int count, double value) const {
    return cv::Point(x0 + count * w / count_max,
                     y0 - static_cast<int>((std::log10(value) - lo) / (hi - lo) * h));
  }
  // The range's ends, printed left of the axis.
  void DrawEnds(cv::Mat& m) const;
};

// An image named in a manifest (or a corner file), resolved against the manifest's folder.
std::string ImagePath(const std::string& image, const std::string& manifest);
// The image at `path`, 240 px wide and in colour, with `corners` (its pixels, OpenCV's convention)
// dotted; empty when the image cannot be read.
cv::Mat Thumbnail(const std::string& path, const std::vector<cv::Point2d>& corners);

}  // namespace orthocal::report
