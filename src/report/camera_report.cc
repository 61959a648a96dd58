#include "orthocal/report/camera_report.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>
#include <sstream>

#include <opencv2/imgproc.hpp>

#include "drawing.h"
#include "html.h"
#include "orthocal/io/atomic_file.h"

namespace orthocal::report {
namespace {

namespace fs = std::filesystem;

cv::Mat Frame(const model::CameraModel& m, double zoom) {
  cv::Mat f(static_cast<int>(std::ceil(m.height * zoom)), static_cast<int>(std::ceil(m.width * zoom)), CV_8UC3,
            cv::Scalar(255, 255, 255));
  cv::rectangle(f, {0, 0}, {f.cols - 1, f.rows - 1}, kGrid, 1);
  return f;
}

// The covered frame shaded, and each used view's hull outlined.
void DrawCoverage(cv::Mat& f, const model::CameraModel& m, double zoom) {
  const model::CoverageIndex coverage = model::CoverageIndex::OfViews(m.views);
  for (int y = 0; y < f.rows; ++y) {
    for (int x = 0; x < f.cols; ++x) {
      if (coverage.Inside(Eigen::Vector2d(x / zoom, y / zoom))) f.at<cv::Vec3b>(y, x) = cv::Vec3b(235, 235, 235);
    }
  }
  for (const model::CameraView& v : m.views) {
    if (v.excluded || v.hull.size() < 3) continue;
    std::vector<cv::Point> h;
    for (const Eigen::Vector2d& p : v.hull) h.emplace_back(static_cast<int>(p.x() * zoom), static_cast<int>(p.y() * zoom));
    cv::polylines(f, h, true, kGrid, 1, cv::LINE_AA);
  }
}

cv::Mat Titled(const cv::Mat& panel, const std::string& title, const std::string& subtitle) {
  cv::Mat band(56, panel.cols, CV_8UC3, cv::Scalar(255, 255, 255));
  cv::putText(band, title, {12, 22}, cv::FONT_HERSHEY_SIMPLEX, 0.55, kInk, 1, cv::LINE_AA);
  cv::putText(band, subtitle, {12, 46}, cv::FONT_HERSHEY_SIMPLEX, 0.45, kInk, 1, cv::LINE_AA);
  cv::Mat out;
  cv::vconcat(band, panel, out);
  return out;
}

// (a) The lens against its pinhole core: P(u) − (c + J u) over the covered frame, J = ∂P/∂u at
// the axis. (b) Every used corner's residual.
cv::Mat DistortionAndResiduals(const camera::CameraCalibration& c, double zoom) {
  const model::CameraModel& m = c.model;
  const double level = m.DefaultLevel();
  Eigen::Matrix2d j;
  const Eigen::Vector2d centre = m.Forward(Eigen::Vector2d::Zero(), m.gauge_level, &j);
  const model::CoverageIndex coverage = model::CoverageIndex::OfViews(m.views);
  std::vector<std::pair<Eigen::Vector2d, Eigen::Vector2d>> field;
  const double step = std::max(m.width, m.height) / 24.0;
  for (double y = 0.5 * step; y < m.height; y += step) {
    for (double x = 0.5 * step; x < m.width; x += step) {
      const Eigen::Vector2d p(x, y);
      if (!coverage.Inside(p)) continue;
      const auto u = m.UnprojectToU(p, level);
      if (!u) continue;
      field.emplace_back(centre + j * *u, p - (centre + j * *u));
    }
  }
  double longest = 0;
  for (const auto& [at, d] : field) longest = std::max(longest, d.norm());
  const double scale_a = ArrowScale(longest, 0.9 * step);
  cv::Mat a = Frame(m, zoom);
  DrawCoverage(a, m, zoom);
  for (const auto& [at, d] : field) {
    const cv::Point2d p(at.x() * zoom, at.y() * zoom), q = p + cv::Point2d(d.x(), d.y()) * scale_a * zoom;
    cv::circle(a, p, 1, kInk, cv::FILLED, cv::LINE_AA);
    cv::arrowedLine(a, p, q, kBlue, 1, cv::LINE_AA, 0, 0.2);
  }
  a = Titled(a, "(a) the lens against its pinhole core: P(u) - (c + J u) over the covered frame",
             "arrows x" + (scale_a >= 1 ? Fixed(scale_a, 0) : Fixed(scale_a, 2)) + ", longest " + Fixed(longest, 2) + " px");
  double worst = 0;
  for (const camera::CameraCornerResidual& r : c.residuals) worst = std::max(worst, r.residual.norm());
  const double scale_b = ArrowScale(worst, 30.0);
  cv::Mat b = Frame(m, zoom);
  DrawCoverage(b, m, zoom);
  for (const camera::CameraCornerResidual& r : c.residuals) {
    const cv::Point2d p(r.pixel.x() * zoom, r.pixel.y() * zoom), q = p + cv::Point2d(r.residual.x(), r.residual.y()) * scale_b * zoom;
    cv::arrowedLine(b, p, q, r.residual.norm() > 4 * m.summary.rms ? kRed : kBlue, 1, cv::LINE_AA, 0, 0.2);
  }
  b = Titled(b, "(b) residual of every corner, observed - model (red: beyond 4x the RMS)",
             "arrows x" + (scale_b >= 1 ? Fixed(scale_b, 0) : Fixed(scale_b, 2)) + ", longest " + Fixed(worst, 3) + " px");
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
    cv::rectangle(f, {x0 + i * bar + 1, y0 - bh}, {x0 + (i + 1) * bar - 2, y0}, v.excluded ? kRed : kBlue, cv::FILLED);
  }
  const int median_y = y0 - static_cast<int>(m.summary.rms / top * h);
  cv::line(f, {x0, median_y}, {x0 + n * bar, median_y}, kGreen, 1, cv::LINE_AA);
  cv::putText(f, "RMS per view, px (red: excluded; green: all used corners)", {12, 22}, cv::FONT_HERSHEY_SIMPLEX, 0.5, kInk, 1,
              cv::LINE_AA);
  cv::putText(f, Fixed(top, 3), {4, y0 - h + 4}, cv::FONT_HERSHEY_SIMPLEX, 0.35, kInk, 1, cv::LINE_AA);
  cv::putText(f, "0", {30, y0}, cv::FONT_HERSHEY_SIMPLEX, 0.35, kInk, 1, cv::LINE_AA);
  cv::putText(f, "views in order", {x0, y0 + 22}, cv::FONT_HERSHEY_SIMPLEX, 0.4, kInk, 1, cv::LINE_AA);
  return f;
}

cv::Mat DegreePlot(const camera::CameraCalibration& c) {
  cv::Mat f(260, 460, CV_8UC3, cv::Scalar(255, 255, 255));
  cv::putText(f, "held-out views RMS by total degree (log scale)", {12, 22}, cv::FONT_HERSHEY_SIMPLEX, 0.5, kInk, 1, cv::LINE_AA);
  if (c.trials.empty()) return f;
  double lo = 1e300, hi = -1e300;
  int dmax = 1;
  for (const camera::CameraDegreeTrial& t : c.trials) {
    lo = std::min(lo, std::log10(t.cv_rms)), hi = std::max(hi, std::log10(t.cv_rms));
    dmax = std::max(dmax, t.degree);
  }
  if (hi - lo < 1e-6) hi = lo + 1;
  const int x0 = 60, y0 = 210, w = 300, h = 160;
  cv::line(f, {x0, y0}, {x0 + w, y0}, kInk, 1);
  cv::line(f, {x0, y0}, {x0, y0 - h}, kInk, 1);
  const cv::Scalar colour[3] = {kBlue, kGreen, cv::Scalar(20, 140, 220)};
  std::map<std::pair<int, int>, std::vector<cv::Point>> lines;
  for (const camera::CameraDegreeTrial& t : c.trials) {
    const cv::Point p(x0 + t.degree * w / dmax, y0 - static_cast<int>((std::log10(t.cv_rms) - lo) / (hi - lo) * h));
    if (t.radial == t.degree) lines[{static_cast<int>(t.core), t.level_degree}].push_back(p);
    const bool chosen = t.core == c.model.core && t.degree == c.degree && t.radial == c.radial && t.level_degree == c.level_degree;
    cv::circle(f, p, chosen ? 5 : 2, chosen ? kRed : colour[static_cast<int>(t.core)], chosen ? 2 : cv::FILLED, cv::LINE_AA);
  }
  for (const auto& [key, points] : lines) cv::polylines(f, points, false, colour[key.first], 1, cv::LINE_AA);
  const char* names[3] = {"pinhole", "equidistant", "stereographic"};
  for (int k = 0; k < 3; ++k) {
    cv::putText(f, names[k], {x0 + w + 10, 60 + 18 * k}, cv::FONT_HERSHEY_SIMPLEX, 0.4, colour[k], 1, cv::LINE_AA);
  }
  cv::putText(f, Fixed(std::pow(10, hi), 4), {2, y0 - h + 4}, cv::FONT_HERSHEY_SIMPLEX, 0.35, kInk, 1, cv::LINE_AA);
  cv::putText(f, Fixed(std::pow(10, lo), 4), {2, y0}, cv::FONT_HERSHEY_SIMPLEX, 0.35, kInk, 1, cv::LINE_AA);
  cv::putText(f, "total degree (max " + std::to_string(dmax) + "); dots off the lines: + radial terms; red: chosen",
              {x0, y0 + 22}, cv::FONT_HERSHEY_SIMPLEX, 0.4, kInk, 1, cv::LINE_AA);
  return f;
}

}  // namespace

std::string WriteCameraReport(const std::string& dir, const camera::CameraCalibration& c) {
  const model::CameraModel& m = c.model;
  const double zoom = std::min(1.0, 900.0 / std::max(1, m.width));
  io::WriteImageAtomically((fs::path(dir) / "distortion.png").string(), DistortionAndResiduals(c, zoom));
  io::WriteImageAtomically((fs::path(dir) / "views.png").string(), ViewBars(m));
  io::WriteImageAtomically((fs::path(dir) / "degrees.png").string(), DegreePlot(c));
  const model::CameraSummary& s = m.summary;
  Eigen::Matrix2d j;
  const Eigen::Vector2d axis = m.Forward(Eigen::Vector2d::Zero(), m.gauge_level, &j);
  int used = 0;
  for (const model::CameraView& v : m.views) used += v.excluded ? 0 : 1;
  std::ostringstream h;
  h << "<!doctype html>\n<html><head><meta charset=\"utf-8\"><title>orthocal camera calibration report</title>\n" << kStyle
    << "</head><body>\n<h1>orthocal camera calibration report</h1>\n<p><code>" << Html(m.manifest) << "</code>: " << used
    << " of " << m.views.size() << " views used, " << s.observations << " corner observations, " << m.width << "&times;"
    << m.height << ".</p>\n<table>\n"
    << "<tr><td>start</td><td>" << Html(s.initialisation) << ", RMS " << Fixed(s.initial_rms, 4) << " px</td></tr>\n"
    << "<tr><td>lens</td><td>" << model::CoreName(m.core) << " core, total degree " << c.degree
    << (c.radial > c.degree ? " + radial terms to degree " + std::to_string(c.radial) : "")
    << (c.level_degree ? ", level degree " + std::to_string(c.level_degree) : "") << "</td></tr>\n"
    << "<tr><td>fit RMS</td><td>" << Fixed(s.rms, 4) << " px after " << s.iterations << " alternations</td></tr>\n"
    << "<tr><td>held-out views</td><td>" << Fixed(s.view_cv_rms, 4) << " px (cross-validation by view, split halves)</td></tr>\n"
    << "<tr><td>principal point (gauge)</td><td>" << Fixed(axis.x(), 2) << ", " << Fixed(axis.y(), 2) << "; pinhole at the axis fx "
    << Fixed(j(0, 0), 2) << ", fy " << Fixed(j(1, 1), 2) << "</td></tr>\n"
    << "<tr><td>covered</td><td>" << Fixed(100 * s.coverage, 1) << " % of the frame</td></tr>\n"
    << "<tr><td>unprojection round trip</td><td>inverse polynomial " << Fixed(s.round_trip_rms, 4) << " px RMS ("
    << Fixed(s.round_trip_max, 3) << " max); with Newton " << Fixed(s.newton_max * 1e9, 3) << "e-9 px max</td></tr>\n";
  if (s.crosscheck_rms) {
    h << "<tr><td>joint Ceres cross-check</td><td>" << *s.crosscheck_rms << " px RMS, " << *s.crosscheck_max
      << " px max from the alternation</td></tr>\n";
  }
  h << "</table>\n<h2>Distortion and residuals</h2>\n<p>(a) How far the lens is from a pinhole camera with the same axis and "
       "focal lengths, over the frame the views cover (shaded; each view's hull outlined). (b) Every corner's residual. "
       "The arrow scales are printed on each panel.</p>\n<img src=\"distortion.png\" alt=\"distortion and residuals\">\n"
    << "<h2>Views</h2>\n<img src=\"views.png\" alt=\"RMS per view\">\n<table><tr><th>view</th><th>images</th><th>corners</th>"
       "<th>RMS, px</th><th>note</th></tr>\n";
  for (const model::CameraView& v : m.views) {
    h << "<tr><td>" << Html(v.id) << "</td><td>" << v.images.size() << "</td><td>" << v.corners << "</td><td>" << Fixed(v.rms, 4)
      << "</td><td>" << Html(v.note) << "</td></tr>\n";
  }
  h << "</table>\n<h2>Core and degree</h2>\n<p>Every candidate the search tried, by its cross-validation over views.</p>\n"
    << "<img src=\"degrees.png\" alt=\"degree search\">\n";
  WriteOutlierTable(h, "Outlier corners excluded", "studentised residual, px", m.outliers);
  if (!c.notes.empty()) {
    h << "<h2>Notes</h2>\n<ul>\n";
    for (const std::string& n : c.notes) h << "<li>" << Html(n) << "</li>\n";
    h << "</ul>\n";
  }
  h << "</body></html>\n";
  const std::string index = (fs::path(dir) / "index.html").string();
  io::WriteFileAtomically(index, h.str());
  return index;
}

}  // namespace orthocal::report
