#include "orthocal/report/camera_report.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>
#include <map>
#include <optional>
#include <sstream>

#include <opencv2/imgproc.hpp>

#include "camera_figures.h"
#include "drawing.h"
#include "html.h"
#include "orthocal/camera/camera_summary.h"
#include "orthocal/io/atomic_file.h"

namespace orthocal::report {
namespace {

namespace fs = std::filesystem;

cv::Mat Frame(const model::CameraModel& m, double zoom) {
  cv::Mat f(static_cast<int>(std::ceil(m.height * zoom)),
            static_cast<int>(std::ceil(m.width * zoom)), CV_8UC3, cv::Scalar(255, 255, 255));
  cv::rectangle(f, {0, 0}, {f.cols - 1, f.rows - 1}, kGrid, 1);
  return f;
}

// The covered frame shaded, and each used view's hull outlined.
void DrawCoverage(cv::Mat& f, const model::CameraModel& m, double zoom) {
  const model::CoverageIndex coverage = model::CoverageIndex::OfViews(m.views);
  for (int y = 0; y < f.rows; ++y) {
    for (int x = 0; x < f.cols; ++x) {
      if (coverage.Inside(Eigen::Vector2d(x / zoom, y / zoom)))
        f.at<cv::Vec3b>(y, x) = cv::Vec3b(235, 235, 235);
    }
  }
  for (const model::CameraView& v : m.views) {
    if (v.excluded || v.hull.size() < 3) continue;
    std::vector<cv::Point> h;
    for (const Eigen::Vector2d& p : v.hull)
      h.emplace_back(static_cast<int>(p.x() * zoom), static_cast<int>(p.y() * zoom));
    cv::polylines(f, h, true, kGrid, 1, cv::LINE_AA);
  }
}

// (a) The lens against its pinhole core: P(u) − (c + J u) over the covered frame, J = ∂P/∂u at
// the axis. (b) Every used corner's residual.
cv::Mat DistortionAndResiduals(const camera::CameraCalibration& c, double zoom) {
  const model::CameraModel& m = c.model;
  const double level = m.DefaultLevel();
  Eigen::Matrix2d j;
  const Eigen::Vector2d centre = m.Forward(Eigen::Vector2d::Zero(), m.gauge_level, &j);
  const model::CoverageIndex coverage = model::CoverageIndex::OfViews(m.views);
  struct Arrow {
    Eigen::Vector2d at, d;
    bool covered;
  };
  std::vector<Arrow> field;
  const double step = std::max(m.width, m.height) / 24.0;
  for (double y = 0.5 * step; y < m.height; y += step) {
    for (double x = 0.5 * step; x < m.width; x += step) {
      const Eigen::Vector2d p(x, y);
      const auto u = m.UnprojectToU(p, level);
      if (!u) continue;
      field.push_back({centre + j * *u, p - (centre + j * *u), coverage.Inside(p)});
    }
  }
  double longest = 0;
  for (const Arrow& f : field) longest = std::max(longest, f.d.norm());
  const double scale_a = ArrowScale(longest, 0.9 * step);
  cv::Mat a = Frame(m, zoom);
  DrawCoverage(a, m, zoom);
  for (const Arrow& f : field) {
    const cv::Point2d p(f.at.x() * zoom, f.at.y() * zoom),
        q = p + cv::Point2d(f.d.x(), f.d.y()) * scale_a * zoom;
    cv::circle(a, p, 1, f.covered ? kInk : kGrid, cv::FILLED, cv::LINE_AA);
    cv::arrowedLine(a, p, q, f.covered ? kBlue : cv::Scalar(200, 170, 140), 1, cv::LINE_AA, 0, 0.2);
  }
  a = Titled(a,
             "(a) the lens against its pinhole core: P(u) - (c + J u); pale beyond the views "
             "(extrapolated)",
             "arrows x" + (scale_a >= 1 ? Fixed(scale_a, 0) : Fixed(scale_a, 2)) + ", longest " +
                 Fixed(longest, 2) + " px");
  double worst = 0;
  for (const camera::CameraCornerResidual& r : c.residuals)
    worst = std::max(worst, r.residual.norm());
  const double scale_b = ArrowScale(worst, 30.0);
  cv::Mat b = Frame(m, zoom);
  DrawCoverage(b, m, zoom);
  for (const camera::CameraCornerResidual& r : c.residuals) {
    const cv::Point2d p(r.pixel.x() * zoom, r.pixel.y() * zoom),
        q = p + cv::Point2d(r.residual.x(), r.residual.y()) * scale_b * zoom;
    cv::arrowedLine(b, p, q, r.residual.norm() > 4 * m.summary.rms ? kRed : kBlue, 1, cv::LINE_AA,
                    0, 0.2);
  }
  b = Titled(b, "(b) residual of every corner, observed - model (red: beyond 4x the RMS)",
             "arrows x" + (scale_b >= 1 ? Fixed(scale_b, 0) : Fixed(scale_b, 2)) + ", longest " +
                 Fixed(worst, 3) + " px");
  cv::Mat both;
  cv::vconcat(a, b, both);
  return both;
}

cv::Mat ViewBars(const model::CameraModel& m) {
  const int n = static_cast<int>(m.views.size());
  const int bar = std::max(4, std::min(24, 840 / std::max(1, n)));
  cv::Mat f(260, 60 + n * bar + 20, CV_8UC3, cv::Scalar(255, 255, 255));
  double top = 0;
  for (const model::CameraView& v : m.views) top = std::max(top, v.rms);
  if (!(top > 0)) top = 1;
  const int x0 = 50, y0 = 220, h = 170;
  cv::line(f, {x0, y0}, {x0 + n * bar, y0}, kInk, 1);
  cv::line(f, {x0, y0}, {x0, y0 - h}, kInk, 1);
  for (int i = 0; i < n; ++i) {
    const model::CameraView& v = m.views[static_cast<size_t>(i)];
    const int bh = static_cast<int>(v.rms / top * h);
    cv::rectangle(f, {x0 + i * bar + 1, y0 - bh}, {x0 + (i + 1) * bar - 2, y0},
                  v.excluded ? kRed : kBlue, cv::FILLED);
  }
  const int median_y = y0 - static_cast<int>(m.summary.rms / top * h);
  cv::line(f, {x0, median_y}, {x0 + n * bar, median_y}, kGreen, 1, cv::LINE_AA);
  cv::putText(f, "RMS per view, px (red: excluded; green: all used corners)", {12, 22},
              cv::FONT_HERSHEY_SIMPLEX, 0.5, kInk, 1, cv::LINE_AA);
  cv::putText(f, Fixed(top, 3), {4, y0 - h + 4}, cv::FONT_HERSHEY_SIMPLEX, 0.35, kInk, 1,
              cv::LINE_AA);
  cv::putText(f, "0", {30, y0}, cv::FONT_HERSHEY_SIMPLEX, 0.35, kInk, 1, cv::LINE_AA);
  cv::putText(f, "views in order", {x0, y0 + 22}, cv::FONT_HERSHEY_SIMPLEX, 0.4, kInk, 1,
              cv::LINE_AA);
  return f;
}

cv::Mat DegreePlot(const camera::CameraCalibration& c) {
  cv::Mat f(260, 460, CV_8UC3, cv::Scalar(255, 255, 255));
  cv::putText(f, "held-out views RMS by total degree (log scale)", {12, 22},
              cv::FONT_HERSHEY_SIMPLEX, 0.5, kInk, 1, cv::LINE_AA);
  if (c.trials.empty()) return f;
  LogPlot plot;
  plot.x0 = 60, plot.y0 = 210, plot.w = 300, plot.h = 160;
  for (const camera::CameraDegreeTrial& t : c.trials) plot.Take(t.cv_rms, t.degree);
  plot.DrawAxes(f);
  const cv::Scalar colour[3] = {kBlue, kGreen, cv::Scalar(20, 140, 220)};
  std::map<std::pair<int, int>, std::vector<cv::Point>> lines;
  for (const camera::CameraDegreeTrial& t : c.trials) {
    const cv::Point p = plot.At(t.degree, t.cv_rms);
    if (t.radial == t.degree) lines[{static_cast<int>(t.core), t.level_degree}].push_back(p);
    const bool chosen = t.core == c.model.core && t.degree == c.degree && t.radial == c.radial &&
                        t.level_degree == c.level_degree;
    cv::circle(f, p, chosen ? 5 : 2, chosen ? kRed : colour[static_cast<int>(t.core)],
               chosen ? 2 : cv::FILLED, cv::LINE_AA);
  }
  for (const auto& [key, points] : lines)
    cv::polylines(f, points, false, colour[key.first], 1, cv::LINE_AA);
  const char* names[3] = {"pinhole", "equidistant", "stereographic"};
  for (int k = 0; k < 3; ++k) {
    cv::putText(f, names[k], {plot.x0 + plot.w + 10, 60 + 18 * k}, cv::FONT_HERSHEY_SIMPLEX, 0.4,
                colour[k], 1, cv::LINE_AA);
  }
  plot.DrawEnds(f);
  cv::putText(f,
              "total degree (max " + std::to_string(plot.count_max) +
                  "); dots off the lines: + radial terms; red: chosen",
              {plot.x0, plot.y0 + 22}, cv::FONT_HERSHEY_SIMPLEX, 0.4, kInk, 1, cv::LINE_AA);
  return f;
}

// A colour bar for a log-scaled map: `lo` to `hi`, labelled at its ends and middle.
cv::Mat ColourBar(int width, double lo, double hi, const std::string& unit) {
  cv::Mat ramp(1, 256, CV_8UC1);
  for (int i = 0; i < 256; ++i) ramp.at<uchar>(0, i) = static_cast<uchar>(i);
  cv::Mat colours;
  cv::applyColorMap(ramp, colours, cv::COLORMAP_VIRIDIS);
  cv::Mat bar(44, width, CV_8UC3, cv::Scalar(255, 255, 255));
  const int x0 = 12, w = width - 24;
  for (int x = 0; x < w; ++x) {
    cv::line(bar, {x0 + x, 4}, {x0 + x, 18}, colours.at<cv::Vec3b>(0, x * 255 / std::max(1, w - 1)),
             1);
  }
  for (double f : {0.0, 0.5, 1.0}) {
    const double v = lo * std::pow(hi / lo, f);
    const std::string label = Fixed(v, v < 0.01 ? 4 : 3) + (f == 1.0 ? " " + unit : "");
    const int x = x0 + static_cast<int>(f * (w - 1)) - (f == 0 ? 0 : f == 1 ? 90 : 20);
    cv::putText(bar, label, {x, 36}, cv::FONT_HERSHEY_SIMPLEX, 0.4, kInk, 1, cv::LINE_AA);
  }
  return bar;
}

// (a) How many views cover each pixel; (b) the predicted projection uncertainty over the frame,
// log scale, the views' hulls outlined: where it is large, more views are needed.
cv::Mat CoverageAndUncertainty(const camera::CameraCalibration& c, double zoom) {
  const model::CameraModel& m = c.model;
  cv::Mat count = cv::Mat::zeros(m.height, m.width, CV_16UC1);
  int most = 0;
  for (const model::CameraView& v : m.views) {
    if (v.excluded || v.hull.size() < 3) continue;
    cv::Mat one = cv::Mat::zeros(m.height, m.width, CV_16UC1);
    std::vector<cv::Point> h;
    for (const Eigen::Vector2d& p : v.hull)
      h.emplace_back(static_cast<int>(std::lround(p.x())), static_cast<int>(std::lround(p.y())));
    cv::fillConvexPoly(one, h, cv::Scalar(1));
    count += one;
  }
  double top = 0;
  cv::minMaxLoc(count, nullptr, &top);
  most = std::max(1, static_cast<int>(top));
  cv::Mat grey;
  count.convertTo(grey, CV_8UC1, -200.0 / most, 255.0);  // white: no view; darker: more
  cv::Mat a;
  cv::cvtColor(grey, a, cv::COLOR_GRAY2BGR);
  cv::resize(a, a,
             cv::Size(static_cast<int>(std::ceil(m.width * zoom)),
                      static_cast<int>(std::ceil(m.height * zoom))),
             0, 0, cv::INTER_AREA);
  cv::rectangle(a, {0, 0}, {a.cols - 1, a.rows - 1}, kGrid, 1);
  a = Titled(a, "(a) views covering each pixel: white none, darkest " + std::to_string(most),
             Fixed(100 * m.summary.coverage, 1) + " % of the frame inside some view's corners");
  const camera::UncertaintyGrid& g = c.uncertainty_grid;
  if (g.sigma.empty()) return a;
  double lo = 1e300, hi = 0;
  for (double v : g.sigma) {
    if (std::isfinite(v) && v > 0) lo = std::min(lo, v), hi = std::max(hi, v);
  }
  if (!(hi > 0)) return a;
  hi = std::min(hi, 100 * lo);
  if (hi < 1.5 * lo) hi = 1.5 * lo;
  cv::Mat index(g.rows, g.cols, CV_8UC1), missing(g.rows, g.cols, CV_8UC1, cv::Scalar(0));
  for (int r = 0; r < g.rows; ++r) {
    for (int col = 0; col < g.cols; ++col) {
      const double v = g.At(col, r);
      if (!std::isfinite(v)) {
        missing.at<uchar>(r, col) = 255;
        index.at<uchar>(r, col) = 255;
        continue;
      }
      const double f = std::clamp(std::log(std::max(v, lo) / lo) / std::log(hi / lo), 0.0, 1.0);
      index.at<uchar>(r, col) = static_cast<uchar>(std::lround(255 * f));
    }
  }
  const cv::Size size(static_cast<int>(std::ceil(m.width * zoom)),
                      static_cast<int>(std::ceil(m.height * zoom)));
  cv::resize(
      index, index,
      cv::Size(static_cast<int>(g.cols * g.step * zoom), static_cast<int>(g.rows * g.step * zoom)),
      0, 0, cv::INTER_LINEAR);
  cv::resize(missing, missing, index.size(), 0, 0, cv::INTER_NEAREST);
  cv::Mat b;
  cv::applyColorMap(index, b, cv::COLORMAP_VIRIDIS);
  b.setTo(cv::Scalar(150, 150, 150), missing);
  b = b(cv::Rect(0, 0, std::min(size.width, b.cols), std::min(size.height, b.rows))).clone();
  for (const model::CameraView& v : m.views) {
    if (v.excluded || v.hull.size() < 3) continue;
    std::vector<cv::Point> h;
    for (const Eigen::Vector2d& p : v.hull)
      h.emplace_back(static_cast<int>(p.x() * zoom), static_cast<int>(p.y() * zoom));
    cv::polylines(b, h, true, cv::Scalar(255, 255, 255), 1, cv::LINE_AA);
  }
  const model::CameraSummary& s = m.summary;
  b = Titled(b,
             "(b) predicted projection uncertainty, 1 sigma per component (log scale; views' hulls "
             "in white)",
             "centre " +
                 (s.uncertainty_center ? Fixed(*s.uncertainty_center, 4) : std::string("-")) +
                 " px, covered median " +
                 (s.uncertainty_covered_median ? Fixed(*s.uncertainty_covered_median, 4)
                                               : std::string("-")) +
                 " px, frame corners up to " +
                 (s.uncertainty_corners ? Fixed(*s.uncertainty_corners, 4) : std::string("-")) +
                 " px; grey: no ray");
  cv::Mat bar = ColourBar(b.cols, lo, hi, "px");
  cv::Mat out;
  cv::vconcat(std::vector<cv::Mat>{a, b, bar}, out);
  return out;
}

// The worst views' residuals as vector plots, one panel each (up to four), at a common scale.
cv::Mat WorstViews(const camera::CameraCalibration& c, double zoom, std::vector<int>* shown) {
  const model::CameraModel& m = c.model;
  std::vector<int> order;
  for (size_t i = 0; i < m.views.size(); ++i) {
    if (!m.views[i].excluded) order.push_back(static_cast<int>(i));
  }
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) {
    return m.views[static_cast<size_t>(a)].rms > m.views[static_cast<size_t>(b)].rms;
  });
  order.resize(std::min<size_t>(order.size(), 4));
  *shown = order;
  double worst = 0;
  for (const camera::CameraCornerResidual& r : c.residuals) {
    if (std::find(order.begin(), order.end(), r.view) != order.end())
      worst = std::max(worst, r.residual.norm());
  }
  const double half = 0.5 * zoom;
  const double scale = ArrowScale(worst, 40.0);
  std::vector<cv::Mat> panels;
  for (int v : order) {
    cv::Mat f(static_cast<int>(std::ceil(m.height * half)),
              static_cast<int>(std::ceil(m.width * half)), CV_8UC3, cv::Scalar(255, 255, 255));
    cv::rectangle(f, {0, 0}, {f.cols - 1, f.rows - 1}, kGrid, 1);
    const model::CameraView& view = m.views[static_cast<size_t>(v)];
    std::vector<cv::Point> h;
    for (const Eigen::Vector2d& p : view.hull)
      h.emplace_back(static_cast<int>(p.x() * half), static_cast<int>(p.y() * half));
    if (h.size() >= 3) cv::fillConvexPoly(f, h, kShade);
    for (const camera::CameraCornerResidual& r : c.residuals) {
      if (r.view != v) continue;
      const cv::Point2d p(r.pixel.x() * half, r.pixel.y() * half);
      const cv::Point2d q = p + cv::Point2d(r.residual.x(), r.residual.y()) * scale * half;
      cv::circle(f, p, 1, kInk, cv::FILLED, cv::LINE_AA);
      cv::arrowedLine(f, p, q, r.residual.norm() > 4 * m.summary.rms ? kRed : kBlue, 1, cv::LINE_AA,
                      0, 0.25);
    }
    panels.push_back(Titled(f,
                            "view " + view.id + ": RMS " + Fixed(view.rms, 4) + " px, " +
                                std::to_string(view.corners) + " corners",
                            "arrows x" + Fixed(scale, scale >= 1 ? 0 : 2)));
  }
  if (panels.empty()) return cv::Mat(40, 200, CV_8UC3, cv::Scalar(255, 255, 255));
  while (panels.size() % 2)
    panels.push_back(cv::Mat(panels[0].size(), CV_8UC3, cv::Scalar(255, 255, 255)));
  std::vector<cv::Mat> rows;
  for (size_t i = 0; i < panels.size(); i += 2) {
    cv::Mat row;
    cv::hconcat(panels[i], panels[i + 1], row);
    rows.push_back(row);
  }
  cv::Mat out;
  cv::vconcat(rows, out);
  return out;
}

// Up to 12 views, evenly spread, each its first image with its corners (a corner file has none),
// as view_N.png.
std::vector<Figure> WriteViewThumbnails(const std::string& dir,
                                        const camera::CameraCalibration& c) {
  const model::CameraModel& m = c.model;
  std::vector<Figure> thumbs;
  const size_t n_views = m.views.size(), shown = std::min<size_t>(12, n_views);
  for (size_t t = 0; t < shown; ++t) {
    const size_t i = shown > 1 ? t * (n_views - 1) / (shown - 1) : 0;
    const model::CameraView& v = m.views[i];
    if (v.images.empty()) continue;
    std::vector<cv::Point2d> corners;
    for (const camera::CameraCornerResidual& r : c.residuals) {
      if (r.view == static_cast<int>(i)) corners.emplace_back(r.pixel.x(), r.pixel.y());
    }
    const cv::Mat o = Thumbnail(ImagePath(v.images.front(), m.manifest), corners);
    if (o.empty()) continue;
    const std::string name = "view_" + std::to_string(i) + ".png";
    io::WriteImageAtomically((fs::path(dir) / name).string(), o);
    thumbs.push_back({name, "view " + v.id + ": " + v.images.front() + ", " +
                                std::to_string(corners.size()) + " corner observations"});
  }
  return thumbs;
}

// The summary table: the start, the lens, the fit, the held-out figure, the gauge, the coverage,
// the round trip, the cross-check and the predicted uncertainty.
void WriteSummaryTable(std::ostringstream& h, const camera::CameraCalibration& c,
                       const camera::CameraFigures& f) {
  const model::CameraModel& m = c.model;
  const model::CameraSummary& s = m.summary;
  const Eigen::Vector2d& axis = f.axis;
  h << "<h2>Summary</h2>\n<table>\n"
    << "<tr><td>start</td><td>" << Html(s.initialisation) << ", RMS " << Fixed(s.initial_rms, 4)
    << " px</td></tr>\n"
    << "<tr><td>lens</td><td>" << model::CoreName(m.core) << " core, total degree " << c.degree
    << (c.radial > c.degree ? " + radial terms to degree " + std::to_string(c.radial) : "")
    << (c.level_degree ? ", level degree " + std::to_string(c.level_degree) : "") << "</td></tr>\n"
    << "<tr><td>fit RMS</td><td>" << Fixed(s.rms, 4) << " px after " << s.iterations
    << " alternations</td></tr>\n"
    << "<tr><td>held-out views</td><td>" << Fixed(s.view_cv_rms, 4)
    << " px (cross-validation by view, split halves)</td></tr>\n"
    << "<tr><td>principal point (gauge)</td><td>" << Fixed(axis.x(), 2) << ", "
    << Fixed(axis.y(), 2) << "; pinhole at the axis fx " << Fixed(f.fx(), 2) << ", fy "
    << Fixed(f.fy(), 2) << "</td></tr>\n"
    << "<tr><td>covered</td><td>" << Fixed(100 * s.coverage, 1) << " % of the frame</td></tr>\n"
    << "<tr><td>unprojection round trip</td><td>inverse polynomial " << Fixed(s.round_trip_rms, 4)
    << " px RMS (" << Fixed(s.round_trip_max, 3) << " max); with Newton "
    << Fixed(s.newton_max * 1e9, 3) << "e-9 px max</td></tr>\n";
  if (s.crosscheck_rms) {
    h << "<tr><td>joint Ceres cross-check</td><td>" << *s.crosscheck_rms << " px RMS, "
      << *s.crosscheck_max << " px max from the alternation</td></tr>\n";
  }
  if (s.uncertainty_center) {
    h << "<tr><td>predicted projection uncertainty</td><td>centre "
      << Fixed(*s.uncertainty_center, 4) << " px, covered frame median "
      << (s.uncertainty_covered_median ? Fixed(*s.uncertainty_covered_median, 4) : "-") << " / max "
      << (s.uncertainty_covered_max ? Fixed(*s.uncertainty_covered_max, 4) : "-")
      << " px, frame corners up to "
      << (s.uncertainty_corners ? Fixed(*s.uncertainty_corners, 4) : "-")
      << " px (1 sigma per component)</td></tr>\n";
  }
  h << "</table>\n";
}

// The photometry over the frame: the level map and the response.
void WritePhotometrySection(std::ostringstream& h, const model::FramePhotometry& p) {
  h << "<h2>Photometry over the frame</h2>\n<p>The level (true relative radiance) over (pixel, "
       "intensity), degree "
    << p.level.degrees[0] << " in the pixel and " << p.level.degrees[2] << " in intensity, from "
    << p.samples << " samples (" << p.flats << " flats, " << p.white_samples
    << " white-gap samples, " << p.excluded << " left out as gross outliers); level error "
    << Fixed(100 * p.level_rms, 3) << " % RMS, held out by view " << Fixed(100 * p.level_cv_rms, 3)
    << " %. The map is the vignetting and any uneven response together.</p>\n"
    << "<img src=\"photometry.png\" alt=\"photometry over the frame\">\n"
    << "<p>The response: the intensity the fit gives against the level at the frame's centre and "
       "towards two of its "
       "corners (calib.json keeps the fit, not the flats' samples).</p>\n<img "
       "src=\"response.png\" alt=\"response curves\">\n";
}

}  // namespace

std::string WriteCameraReport(const std::string& dir, const camera::CameraCalibration& c,
                              const verdict::Verdict& verdict) {
  const model::CameraModel& m = c.model;
  const double zoom = std::min(1.0, 900.0 / std::max(1, m.width));
  io::WriteImageAtomically((fs::path(dir) / "distortion.png").string(),
                           DistortionAndResiduals(c, zoom));
  io::WriteImageAtomically((fs::path(dir) / "views.png").string(), ViewBars(m));
  io::WriteImageAtomically((fs::path(dir) / "degrees.png").string(), DegreePlot(c));
  io::WriteImageAtomically((fs::path(dir) / "coverage.png").string(),
                           CoverageAndUncertainty(c, zoom));
  if (m.photometry) {
    io::WriteImageAtomically((fs::path(dir) / "photometry.png").string(), Vignetting(m, zoom));
    io::WriteImageAtomically((fs::path(dir) / "response.png").string(), ResponseCurves(m));
  }
  std::vector<int> worst_views;
  io::WriteImageAtomically((fs::path(dir) / "worst_views.png").string(),
                           WorstViews(c, zoom, &worst_views));
  const std::vector<Figure> thumbs = WriteViewThumbnails(dir, c);
  const model::CameraSummary& s = m.summary;
  const camera::CameraFigures f = camera::FiguresOf(c);
  const int used = f.views_used;
  std::ostringstream h;
  h << "<!doctype html>\n<html><head><meta charset=\"utf-8\"><title>orthocal camera calibration "
       "report</title>\n"
    << kStyle << "</head><body>\n<h1>orthocal camera calibration report</h1>\n<p><code>"
    << Html(m.manifest) << "</code>: " << used << " of " << m.views.size() << " views used, "
    << s.observations << " corner observations, " << m.width << "&times;" << m.height << ".</p>\n"
    << ProvenanceHtml(dir, m.manifest);
  WriteVerdictTable(h, verdict);
  WriteSummaryTable(h, c, f);
  h << "<h2>Coverage and uncertainty</h2>\n<p>(a) How many views' corners surround each "
       "pixel. (b) The "
       "predicted projection uncertainty: how far, 1 sigma per component, the model may put a "
       "fixed ray's pixel, from the "
       "corners' noise through the joint estimate of the lens and every view's pose. It grows "
       "beyond the views; where it "
       "is large, take views whose board reaches there.</p>\n<img src=\"coverage.png\" "
       "alt=\"coverage and uncertainty\">\n";
  h << "<h2>Distortion and residuals</h2>\n<p>(a) How far the lens is from a pinhole camera with "
       "the same axis and "
       "focal lengths, over the frame (shaded where the views cover it, each view's hull outlined; "
       "pale arrows beyond, where the model extrapolates). (b) Every corner's residual. "
       "The arrow scales are printed on each panel.</p>\n<img src=\"distortion.png\" "
       "alt=\"distortion and residuals\">\n"
    << "<h2>Views</h2>\n<img src=\"views.png\" alt=\"RMS per "
       "view\">\n<table><tr><th>view</th><th>images</th><th>corners</th>"
       "<th>RMS, px</th><th>note</th></tr>\n";
  for (const model::CameraView& v : m.views) {
    h << "<tr><td>" << Html(v.id) << "</td><td>" << v.images.size() << "</td><td>" << v.corners
      << "</td><td>" << Fixed(v.rms, 4) << "</td><td>" << Html(v.note) << "</td></tr>\n";
  }
  h << "</table>\n<h2>The worst views</h2>\n<p>The residuals of the " << worst_views.size()
    << " views with the largest RMS, observed &minus; model, at one scale: a pattern (a swirl, a "
       "gradient across the "
       "board) rather than noise points at a wrong pose or a board that is not flat.</p>\n"
       "<img src=\"worst_views.png\" alt=\"residuals of the worst views\">\n";
  if (m.photometry) WritePhotometrySection(h, *m.photometry);
  WriteDetections(h,
                  "Views spread over the set, each its first capture with the corners used "
                  "(orange).",
                  thumbs);
  h << "<h2>Core and degree</h2>\n<p>Every candidate the search tried, by its cross-validation "
       "over views.</p>\n"
    << "<img src=\"degrees.png\" alt=\"degree search\">\n";
  WriteOutlierTable(h, "Outlier corners excluded", "studentised residual, px", m.outliers);
  return FinishPage(&h, dir, c.notes);
}

}  // namespace orthocal::report
