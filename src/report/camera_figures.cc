#include "camera_figures.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>
#include <map>
#include <optional>
#include <sstream>

#include <opencv2/imgproc.hpp>

#include "drawing.h"
#include "html.h"
#include "orthocal/camera/camera_summary.h"
#include "orthocal/io/atomic_file.h"

namespace orthocal::report {

cv::Mat Titled(const cv::Mat& panel, const std::string& title, const std::string& subtitle) {
  cv::Mat band(56, panel.cols, CV_8UC3, cv::Scalar(255, 255, 255));
  cv::putText(band, title, {12, 22}, cv::FONT_HERSHEY_SIMPLEX, 0.55, kInk, 1, cv::LINE_AA);
  cv::putText(band, subtitle, {12, 46}, cv::FONT_HERSHEY_SIMPLEX, 0.45, kInk, 1, cv::LINE_AA);
  cv::Mat out;
  cv::vconcat(band, panel, out);
  return out;
}

// The photometry over the frame: the relative sensitivity of each pixel (the vignetting, and any
// non-uniform response): the radiance that gives the centre's intensity at the middle level
// there, over the middle level; beyond the views' hulls it is extrapolated and drawn pale.
// The response over the frame: the intensity (DN) against the level at the frame's centre and at
// the covered points nearest two of its corners, by the photometry's exact inverse (Newton on
// the level polynomial). The samples are not kept in calib.json, so only the fit is drawn.
cv::Mat ResponseCurves(const model::CameraModel& m) {
  cv::Mat out(300, 780, CV_8UC3, cv::Scalar(255, 255, 255));
  const model::FramePhotometry& p = *m.photometry;
  const model::CoverageIndex coverage = model::CoverageIndex::OfViews(m.views);
  const Eigen::Vector2d centre(0.5 * (m.width - 1), 0.5 * (m.height - 1));
  // From a corner towards the centre, the first covered pixel.
  auto inward = [&](const Eigen::Vector2d& corner) {
    for (double t = 0; t <= 1.0; t += 0.01) {
      const Eigen::Vector2d q = corner + t * (centre - corner);
      if (coverage.Inside(q)) return q;
    }
    return centre;
  };
  const std::vector<Eigen::Vector2d> at = {centre, inward(Eigen::Vector2d(0, 0)),
                                           inward(Eigen::Vector2d(m.width - 1, m.height - 1))};
  const double full = m.bit_depth > 8 ? 65535.0 : 255.0;
  const int x0 = 60, y0 = 250, w = 300, h = 210;
  const double top = p.level_max;
  auto point = [&](double level, double dn) {
    return cv::Point2d(x0 + w * level / top, y0 - h * std::clamp(dn / full, -0.05, 1.05));
  };
  cv::rectangle(out, {x0, y0 - h}, {x0 + w, y0}, kGrid, 1);
  const cv::Scalar colours[] = {kBlue, kRed, kGreen};
  const char* names[] = {"the centre", "towards the top left", "towards the bottom right"};
  for (size_t i = 0; i < at.size(); ++i) {
    std::optional<cv::Point2d> last;
    for (int k = 0; k <= 60; ++k) {
      const double level = p.level_min + (p.level_max - p.level_min) * k / 60.0;
      const auto dn = m.Intensity(at[i], level);
      if (!dn) {
        last.reset();
        continue;
      }
      const cv::Point2d q = point(level, *dn);
      if (last) cv::line(out, *last, q, colours[i], 1, cv::LINE_AA);
      last = q;
    }
    cv::putText(
        out, std::string(names[i]) + " (" + Fixed(at[i].x(), 0) + ", " + Fixed(at[i].y(), 0) + ")",
        {x0 + w + 14, y0 - h + 20 + 22 * static_cast<int>(i)}, cv::FONT_HERSHEY_SIMPLEX, 0.4,
        colours[i], 1, cv::LINE_AA);
  }
  cv::putText(out, "intensity (DN) against level over the frame, from the photometry's fit",
              {12, 20}, cv::FONT_HERSHEY_SIMPLEX, 0.45, kInk, 1, cv::LINE_AA);
  cv::putText(out, "0", {x0 - 4, y0 + 16}, cv::FONT_HERSHEY_SIMPLEX, 0.4, kInk, 1, cv::LINE_AA);
  cv::putText(out, "level " + Fixed(top, 3), {x0 + w - 60, y0 + 16}, cv::FONT_HERSHEY_SIMPLEX, 0.4,
              kInk, 1, cv::LINE_AA);
  cv::putText(out, Fixed(full, 0), {8, y0 - h + 4}, cv::FONT_HERSHEY_SIMPLEX, 0.4, kInk, 1,
              cv::LINE_AA);
  cv::putText(out, "0 DN", {16, y0}, cv::FONT_HERSHEY_SIMPLEX, 0.4, kInk, 1, cv::LINE_AA);
  return out;
}

cv::Mat Vignetting(const model::CameraModel& m, double zoom) {
  const model::FramePhotometry& p = *m.photometry;
  const double level = 0.5 * (p.level_min + p.level_max);
  const Eigen::Vector2d centre(0.5 * (m.width - 1), 0.5 * (m.height - 1));
  const auto reference = m.Intensity(centre, level);
  const int step = 8;
  const int cols = (m.width + step - 1) / step, rows = (m.height + step - 1) / step;
  cv::Mat ratio(rows, cols, CV_64FC1, cv::Scalar(std::numeric_limits<double>::quiet_NaN()));
  double lo = 1e300, hi = -1e300;
  for (int r = 0; r < rows; ++r) {
    for (int c = 0; c < cols; ++c) {
      const Eigen::Vector2d px(c * step + 0.5 * step - 0.5, r * step + 0.5 * step - 0.5);
      if (!reference) continue;
      // The radiance the centre needs for its intensity, over what this pixel needs for it.
      const double needed = m.Level(px, *reference);
      if (!(needed > 0)) continue;
      const double v = level / needed;
      ratio.at<double>(r, c) = v;
      lo = std::min(lo, v), hi = std::max(hi, v);
    }
  }
  const cv::Size size(static_cast<int>(std::ceil(m.width * zoom)),
                      static_cast<int>(std::ceil(m.height * zoom)));
  cv::Mat index(rows, cols, CV_8UC1, cv::Scalar(0));
  if (!(hi > lo)) hi = lo + 1e-6;
  for (int r = 0; r < rows; ++r) {
    for (int c = 0; c < cols; ++c) {
      const double v = ratio.at<double>(r, c);
      index.at<uchar>(r, c) =
          std::isfinite(v) ? static_cast<uchar>(std::lround(255 * (v - lo) / (hi - lo))) : 0;
    }
  }
  cv::resize(index, index,
             cv::Size(static_cast<int>(cols * step * zoom), static_cast<int>(rows * step * zoom)),
             0, 0, cv::INTER_LINEAR);
  cv::Mat f;
  cv::applyColorMap(index, f, cv::COLORMAP_VIRIDIS);
  f = f(cv::Rect(0, 0, std::min(size.width, f.cols), std::min(size.height, f.rows))).clone();
  const model::CoverageIndex coverage = model::CoverageIndex::OfViews(m.views);
  for (int y = 0; y < f.rows; ++y) {
    for (int x = 0; x < f.cols; ++x) {
      if (coverage.Inside(Eigen::Vector2d(x / zoom, y / zoom))) continue;
      cv::Vec3b& c = f.at<cv::Vec3b>(y, x);
      for (int k = 0; k < 3; ++k) c[k] = static_cast<uchar>(0.35 * c[k] + 0.65 * 255);
    }
  }
  f = Titled(
      f, "vignetting: relative sensitivity at level " + Fixed(level, 2) + ", pale beyond the views",
      "from " + std::to_string(p.samples) + " samples of " + std::to_string(p.flats) + " flats" +
          (p.white_samples ? " and white gaps" : "") + "; level error held out by view " +
          Fixed(100 * p.level_cv_rms, 2) + " % RMS");
  cv::Mat bar(44, f.cols, CV_8UC3, cv::Scalar(255, 255, 255));
  cv::Mat ramp(1, 256, CV_8UC1);
  for (int i = 0; i < 256; ++i) ramp.at<uchar>(0, i) = static_cast<uchar>(i);
  cv::Mat colours;
  cv::applyColorMap(ramp, colours, cv::COLORMAP_VIRIDIS);
  const int x0 = 12, w = f.cols - 24;
  for (int x = 0; x < w; ++x)
    cv::line(bar, {x0 + x, 4}, {x0 + x, 18}, colours.at<cv::Vec3b>(0, x * 255 / std::max(1, w - 1)),
             1);
  cv::putText(bar, Fixed(lo, 3), {x0, 36}, cv::FONT_HERSHEY_SIMPLEX, 0.4, kInk, 1, cv::LINE_AA);
  cv::putText(bar, Fixed(hi, 3), {x0 + w - 40, 36}, cv::FONT_HERSHEY_SIMPLEX, 0.4, kInk, 1,
              cv::LINE_AA);
  cv::Mat out;
  cv::vconcat(f, bar, out);
  return out;
}

}  // namespace orthocal::report
