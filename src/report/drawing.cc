#include "drawing.h"

#include <opencv2/imgproc.hpp>

#include "orthocal/core/fixed_text.h"

namespace orthocal::report {

void LogPlot::DrawAxes(cv::Mat& m) {
  if (hi - lo < 1e-6) hi = lo + 1;
  cv::line(m, {x0, y0}, {x0 + w, y0}, kInk, 1);
  cv::line(m, {x0, y0}, {x0, y0 - h}, kInk, 1);
}

void LogPlot::DrawEnds(cv::Mat& m) const {
  cv::putText(m, Fixed(std::pow(10, hi), 4), {2, y0 - h + 4}, cv::FONT_HERSHEY_SIMPLEX, 0.35, kInk,
              1, cv::LINE_AA);
  cv::putText(m, Fixed(std::pow(10, lo), 4), {2, y0}, cv::FONT_HERSHEY_SIMPLEX, 0.35, kInk, 1,
              cv::LINE_AA);
}

}  // namespace orthocal::report
