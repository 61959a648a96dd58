#include "orthocal/report/calibration_report.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <sstream>

#include <opencv2/imgproc.hpp>

#include "drawing.h"
#include "html.h"
#include "orthocal/io/atomic_file.h"
#include "orthocal/io/image_io.h"
#include "orthocal/verdict/quality_verdict.h"

namespace orthocal::report {
namespace {

namespace fs = std::filesystem;

struct CornerVectors {
  std::vector<cv::Point2d> at;
  std::vector<cv::Point2d> deviation, residual;
};

// Per distinct corner at the top level: the mean measured pixel against the homography and
// against the forward fit.
CornerVectors Vectors(const plane::Calibration& cal, const detect::ManifestDetection& d) {
  std::map<int, std::pair<cv::Point2d, int>> sum;
  std::map<int, cv::Point2d> board;
  const double top = cal.levels.back();
  for (const detect::CaptureDetection& c : d.captures) {
    if (c.level != top) continue;
    for (const detect::DetectedCorner& k : c.detection.corners) {
      auto& s = sum[k.tag_id * 4 + k.corner];
      s.first += cv::Point2d(k.pixel_x, k.pixel_y);
      ++s.second;
      board[k.tag_id * 4 + k.corner] = {k.board_x, k.board_y};
    }
  }
  CornerVectors v;
  const Eigen::Matrix3d& h = cal.board_to_pixel;
  for (const auto& [g, s] : sum) {
    const cv::Point2d measured = s.first / s.second, b = board[g];
    const Eigen::Vector3d hp = h * Eigen::Vector3d(b.x, b.y, 1.0);
    const Eigen::Vector3d x(b.x, b.y, top);
    const cv::Point2d fitted(cal.forward[0].fit.map().Evaluate(x)[0],
                             cal.forward[1].fit.map().Evaluate(x)[0]);
    v.at.push_back(measured);
    v.deviation.push_back(measured - cv::Point2d(hp.x() / hp.z(), hp.y() / hp.z()));
    v.residual.push_back(measured - fitted);
  }
  return v;
}

void DrawArrows(cv::Mat& panel, const CornerVectors& v, const std::vector<cv::Point2d>& vec,
                double zoom, const std::string& title, const std::string& unit_note) {
  double longest = 0;
  for (const cv::Point2d& p : vec) longest = std::max(longest, std::hypot(p.x, p.y));
  const double scale = ArrowScale(longest, 40.0);
  for (size_t i = 0; i < v.at.size(); ++i) {
    const cv::Point2d a = v.at[i] * zoom, b = a + vec[i] * scale * zoom;
    cv::circle(panel, a, 2, kInk, cv::FILLED, cv::LINE_AA);
    cv::arrowedLine(panel, a, b, kBlue, 1, cv::LINE_AA, 0, 0.25);
  }
  // The title in a band above the frame, clear of the arrows.
  cv::Mat band(56, panel.cols, CV_8UC3, cv::Scalar(255, 255, 255));
  cv::putText(band, title, {12, 22}, cv::FONT_HERSHEY_SIMPLEX, 0.55, kInk, 1, cv::LINE_AA);
  cv::putText(band,
              "arrows x" + (scale >= 1 ? Fixed(scale, 0) : Fixed(scale, 2)) + ", longest " +
                  Fixed(longest, 3) + " px" + unit_note,
              {12, 46}, cv::FONT_HERSHEY_SIMPLEX, 0.45, kInk, 1, cv::LINE_AA);
  cv::vconcat(band, panel, panel);
}

cv::Mat Frame(const plane::Calibration& cal, double zoom) {
  cv::Mat m(static_cast<int>(std::ceil(cal.height * zoom)),
            static_cast<int>(std::ceil(cal.width * zoom)), CV_8UC3, cv::Scalar(255, 255, 255));
  cv::rectangle(m, {0, 0}, {m.cols - 1, m.rows - 1}, kGrid, 1);
  return m;
}

cv::Mat Histogram(const Eigen::VectorXd& r, const std::string& title) {
  cv::Mat m(220, 360, CV_8UC3, cv::Scalar(255, 255, 255));
  const int bins = 41;
  double lim = 0;
  for (Eigen::Index i = 0; i < r.size(); ++i) lim = std::max(lim, std::abs(r[i]));
  if (!(lim > 0)) lim = 1;
  std::vector<int> count(bins, 0);
  for (Eigen::Index i = 0; i < r.size(); ++i) {
    const int b =
        std::clamp(static_cast<int>(std::floor((r[i] + lim) / (2 * lim) * bins)), 0, bins - 1);
    ++count[b];
  }
  const int peak = std::max(1, *std::max_element(count.begin(), count.end()));
  const int x0 = 20, y0 = 180, w = 320, h = 130;
  for (int b = 0; b < bins; ++b) {
    const int bh = count[b] * h / peak;
    cv::rectangle(m, {x0 + b * w / bins, y0 - bh}, {x0 + (b + 1) * w / bins - 1, y0}, kBlue,
                  cv::FILLED);
  }
  cv::line(m, {x0, y0}, {x0 + w, y0}, kInk, 1);
  cv::line(m, {x0 + w / 2, y0}, {x0 + w / 2, y0 + 5}, kInk, 1);
  cv::putText(m, title, {x0, 24}, cv::FONT_HERSHEY_SIMPLEX, 0.5, kInk, 1, cv::LINE_AA);
  cv::putText(m, "-" + Fixed(lim, 4), {x0 - 5, y0 + 20}, cv::FONT_HERSHEY_SIMPLEX, 0.4, kInk, 1,
              cv::LINE_AA);
  cv::putText(m, "0", {x0 + w / 2 - 4, y0 + 20}, cv::FONT_HERSHEY_SIMPLEX, 0.4, kInk, 1,
              cv::LINE_AA);
  cv::putText(m, Fixed(lim, 4), {x0 + w - 50, y0 + 20}, cv::FONT_HERSHEY_SIMPLEX, 0.4, kInk, 1,
              cv::LINE_AA);
  return m;
}

// The forward intensity at the top level, drawn where the board is in the image.
cv::Mat Vignetting(const plane::Calibration& cal, double zoom, double* lo, double* hi) {
  cv::Mat m = Frame(cal, zoom);
  const plane::FittedComponent* in = cal.Forward("intensity");
  if (!in) return m;
  const AxisScaling& s = cal.forward[0].fit.map().scaling();
  const Eigen::Vector2d b0 = (s.center() - s.half_range()).head(2),
                        b1 = (s.center() + s.half_range()).head(2);
  const int n = 120;
  const double top = cal.levels.back();
  std::vector<double> value((n + 1) * (n + 1));
  std::vector<cv::Point2d> pixel((n + 1) * (n + 1));
  *lo = 1e300, *hi = -1e300;
  for (int j = 0; j <= n; ++j) {
    for (int i = 0; i <= n; ++i) {
      const Eigen::Vector3d x(b0.x() + (b1.x() - b0.x()) * i / n,
                              b0.y() + (b1.y() - b0.y()) * j / n, top);
      const int k = j * (n + 1) + i;
      value[k] = in->fit.map().Evaluate(x)[0];
      pixel[k] = {cal.forward[0].fit.map().Evaluate(x)[0] * zoom,
                  cal.forward[1].fit.map().Evaluate(x)[0] * zoom};
      *lo = std::min(*lo, value[k]);
      *hi = std::max(*hi, value[k]);
    }
  }
  cv::Mat lut(1, 256, CV_8UC1);
  for (int i = 0; i < 256; ++i) lut.at<uchar>(i) = static_cast<uchar>(i);
  cv::Mat colours;
  cv::applyColorMap(lut, colours, cv::COLORMAP_VIRIDIS);
  for (int j = 0; j < n; ++j) {
    for (int i = 0; i < n; ++i) {
      const int k = j * (n + 1) + i;
      const double v = 0.25 * (value[k] + value[k + 1] + value[k + n + 1] + value[k + n + 2]);
      const int c =
          std::clamp(static_cast<int>(255 * (v - *lo) / std::max(1e-12, *hi - *lo)), 0, 255);
      std::vector<cv::Point> quad = {pixel[k], pixel[k + 1], pixel[k + n + 2], pixel[k + n + 1]};
      cv::fillConvexPoly(m, quad, colours.at<cv::Vec3b>(c), cv::LINE_8);
    }
  }
  cv::Mat band(64, m.cols, CV_8UC3, cv::Scalar(255, 255, 255));
  cv::putText(band,
              "forward intensity at level " + Fixed(top, 3) + ": " + Fixed(*lo, 1) + " to " +
                  Fixed(*hi, 1) + " DN",
              {12, 22}, cv::FONT_HERSHEY_SIMPLEX, 0.5, kInk, 1, cv::LINE_AA);
  for (int i = 0; i < 256; ++i) {
    cv::line(band, {12 + i, 34}, {12 + i, 50}, cv::Scalar(colours.at<cv::Vec3b>(i)), 1);
  }
  cv::putText(band, Fixed(*lo, 1), {274, 48}, cv::FONT_HERSHEY_SIMPLEX, 0.4, kInk, 1, cv::LINE_AA);
  cv::putText(band, "...", {320, 48}, cv::FONT_HERSHEY_SIMPLEX, 0.4, kInk, 1, cv::LINE_AA);
  cv::putText(band, Fixed(*hi, 1) + " DN", {344, 48}, cv::FONT_HERSHEY_SIMPLEX, 0.4, kInk, 1,
              cv::LINE_AA);
  cv::vconcat(band, m, m);
  return m;
}

cv::Mat DegreePlot(const plane::FittedComponent& c) {
  cv::Mat m(240, 420, CV_8UC3, cv::Scalar(255, 255, 255));
  cv::putText(m, c.name + ": leave-one-tag-out RMS by terms", {12, 22}, cv::FONT_HERSHEY_SIMPLEX,
              0.5, kInk, 1, cv::LINE_AA);
  if (c.trials.empty()) return m;
  LogPlot plot;
  plot.x0 = 50, plot.y0 = 200, plot.w = 350, plot.h = 160;
  for (const auto& t : c.trials) plot.Take(t.loo_rms, t.terms);
  plot.DrawAxes(m);
  for (const auto& t : c.trials) {
    const bool chosen = t.degrees == c.degrees && t.board_total == c.board_total;
    cv::circle(m, plot.At(t.terms, t.loo_rms), chosen ? 5 : 2, chosen ? kRed : kBlue,
               chosen ? 2 : cv::FILLED, cv::LINE_AA);
  }
  plot.DrawEnds(m);
  cv::putText(m, "terms (max " + std::to_string(plot.count_max) + "); red: chosen",
              {plot.x0, plot.y0 + 22}, cv::FONT_HERSHEY_SIMPLEX, 0.4, kInk, 1, cv::LINE_AA);
  return m;
}

// The response at three corners of the board (nearest the frame's centre, and the two nearest its
// corners): the flats' samples (dots; the dark frame at level 0) and the forward intensity
// polynomial through them (lines), intensity in DN against the level.
cv::Mat ResponseCurves(const plane::Calibration& cal, const detect::ManifestDetection& d) {
  cv::Mat m(300, 780, CV_8UC3, cv::Scalar(255, 255, 255));
  const plane::FittedComponent* in = cal.Forward("intensity");
  if (!in) return m;
  struct Corner {
    int key = -1;
    double bx = 0, by = 0, px = 0, py = 0;
  };
  std::map<int, Corner> corners;
  for (const detect::CaptureDetection& c : d.captures) {
    for (const detect::DetectedCorner& k : c.detection.corners) {
      corners[k.tag_id * 4 + k.corner] = {k.tag_id * 4 + k.corner, k.board_x, k.board_y, k.pixel_x,
                                          k.pixel_y};
    }
  }
  if (corners.empty()) return m;
  auto nearest = [&](double x, double y) {
    const Corner* best = nullptr;
    for (const auto& [key, c] : corners) {
      if (!best || std::hypot(c.px - x, c.py - y) < std::hypot(best->px - x, best->py - y))
        best = &c;
    }
    return *best;
  };
  std::vector<Corner> chosen = {nearest(cal.width / 2.0, cal.height / 2.0), nearest(0, 0),
                                nearest(cal.width, cal.height)};
  const double top = cal.levels.back();
  const double full = cal.bit_depth > 8 ? 65535.0 : 255.0;
  const int x0 = 60, y0 = 250, w = 300, h = 210;
  auto at = [&](double level, double dn) {
    return cv::Point2d(x0 + w * level / top, y0 - h * std::clamp(dn / full, -0.05, 1.05));
  };
  cv::rectangle(m, {x0, y0 - h}, {x0 + w, y0}, kGrid, 1);
  const cv::Scalar colours[] = {kBlue, kRed, kGreen};
  for (size_t i = 0; i < chosen.size(); ++i) {
    cv::Point2d last;
    for (int s = 0; s <= 60; ++s) {
      const double level = top * s / 60.0;
      const cv::Point2d p =
          at(level, in->fit.map().Evaluate(Eigen::Vector3d(chosen[i].bx, chosen[i].by, level))[0]);
      if (s > 0) cv::line(m, last, p, colours[i], 1, cv::LINE_AA);
      last = p;
    }
    for (const detect::CaptureDetection& c : d.captures) {
      for (const detect::DetectedCorner& k : c.detection.corners) {
        if (k.tag_id * 4 + k.corner != chosen[i].key) continue;
        if (k.intensity)
          cv::circle(m, at(c.level, *k.intensity), 3, colours[i], cv::FILLED, cv::LINE_AA);
        if (k.dark_intensity)
          cv::circle(m, at(0.0, *k.dark_intensity), 3, colours[i], 1, cv::LINE_AA);
      }
    }
    const std::string label = (i == 0   ? "nearest the centre"
                               : i == 1 ? "nearest the top left"
                                        : "nearest the bottom right") +
                              std::string(" (") + Fixed(chosen[i].px, 0) + ", " +
                              Fixed(chosen[i].py, 0) + ")";
    cv::putText(m, label, {x0 + w + 14, y0 - h + 20 + 22 * static_cast<int>(i)},
                cv::FONT_HERSHEY_SIMPLEX, 0.4, colours[i], 1, cv::LINE_AA);
  }
  cv::putText(m,
              "intensity (DN) against level: flats' samples (dots; ring: dark frame) and the fit",
              {12, 20}, cv::FONT_HERSHEY_SIMPLEX, 0.45, kInk, 1, cv::LINE_AA);
  cv::putText(m, "0", {x0 - 4, y0 + 16}, cv::FONT_HERSHEY_SIMPLEX, 0.4, kInk, 1, cv::LINE_AA);
  cv::putText(m, "level " + Significant(top), {x0 + w - 50, y0 + 16}, cv::FONT_HERSHEY_SIMPLEX, 0.4,
              kInk, 1, cv::LINE_AA);
  cv::putText(m, Fixed(full, 0), {8, y0 - h + 4}, cv::FONT_HERSHEY_SIMPLEX, 0.4, kInk, 1,
              cv::LINE_AA);
  cv::putText(m, "0 DN", {16, y0}, cv::FONT_HERSHEY_SIMPLEX, 0.4, kInk, 1, cv::LINE_AA);
  return m;
}

// The frame with the hull of every corner seen shaded and the corners dotted.
cv::Mat CoverageMap(const plane::Calibration& cal, const detect::ManifestDetection& d, double zoom,
                    double fraction) {
  cv::Mat m = Frame(cal, zoom);
  std::vector<Eigen::Vector2d> points;
  for (const detect::CaptureDetection& c : d.captures) {
    for (const detect::DetectedCorner& k : c.detection.corners)
      points.emplace_back(k.pixel_x, k.pixel_y);
  }
  std::vector<cv::Point> hull;
  for (const Eigen::Vector2d& p : model::ConvexHull(points))
    hull.emplace_back(cv::Point2d(p.x(), p.y()) * zoom);
  if (hull.size() >= 3) cv::fillConvexPoly(m, hull, cv::Scalar(250, 225, 200), cv::LINE_AA);
  for (const Eigen::Vector2d& p : points)
    cv::circle(m, cv::Point2d(p.x(), p.y()) * zoom, 1, kBlue, cv::FILLED);
  cv::Mat band(32, m.cols, CV_8UC3, cv::Scalar(255, 255, 255));
  cv::putText(
      band, "coverage: " + Fixed(100 * fraction, 0) + " % of the frame inside the corners (shaded)",
      {12, 22}, cv::FONT_HERSHEY_SIMPLEX, 0.5, kInk, 1, cv::LINE_AA);
  cv::vconcat(band, m, m);
  return m;
}

// Up to 12 captures with their corners drawn, as overlay_N.png.
std::vector<Figure> WriteOverlays(const std::string& dir, const detect::ManifestDetection& d) {
  std::vector<Figure> overlays;
  for (size_t i = 0; i < d.captures.size() && overlays.size() < 12; ++i) {
    std::vector<cv::Point2d> corners;
    for (const detect::DetectedCorner& k : d.captures[i].detection.corners)
      corners.emplace_back(k.pixel_x, k.pixel_y);
    const cv::Mat o = Thumbnail(ImagePath(d.captures[i].image, d.manifest), corners);
    if (o.empty()) continue;
    const std::string name = "overlay_" + std::to_string(i) + ".png";
    io::WriteImageAtomically((fs::path(dir) / name).string(), o);
    overlays.push_back({name, d.captures[i].image + ", level " + Significant(d.captures[i].level) +
                                  ", " + std::to_string(d.captures[i].detection.corners.size()) +
                                  " corners"});
  }
  return overlays;
}

// Every component's degree search, as degrees.png: the forward components in the first row,
// the inverse ones in the second.
void WriteDegreeGrid(const std::string& dir, const plane::Calibration& cal) {
  std::vector<cv::Mat> plots;
  for (const plane::FittedComponent& c : cal.forward) plots.push_back(DegreePlot(c));
  for (const plane::FittedComponent& c : cal.inverse) plots.push_back(DegreePlot(c));
  cv::Mat row1, row2, grid;
  const size_t half = (plots.size() + 1) / 2;
  std::vector<cv::Mat> r1(plots.begin(), plots.begin() + half),
      r2(plots.begin() + half, plots.end());
  while (r2.size() < r1.size())
    r2.push_back(cv::Mat(r1[0].size(), r1[0].type(), cv::Scalar(255, 255, 255)));
  cv::hconcat(r1, row1);
  cv::hconcat(r2, row2);
  cv::vconcat(row1, row2, grid);
  io::WriteImageAtomically((fs::path(dir) / "degrees.png").string(), grid);
}

// A table of fitted components: degrees, terms, RMS, leave-one-out RMS, noise, outliers.
void WriteComponentTable(std::ostringstream& h, const char* title,
                         const std::vector<plane::FittedComponent>& comps) {
  h << "<h2>" << title
    << "</h2>\n<table><tr><th>component</th><th>degrees</th><th>terms</th><th>observations</th>"
    << "<th>RMS</th><th>max</th><th>LOO RMS</th><th>noise "
       "&sigma;&#770;</th><th>outliers</th><th>unit</th></tr>\n";
  for (const plane::FittedComponent& c : comps) {
    const ComponentDiagnostics& dg = c.fit.diagnostics()[0];
    const std::string deg = plane::DegreesLabel(c.degrees, c.board_total);
    // Board units small enough to print as 0.00000 are shown in µm (or mm).
    double f = 1;
    const std::string unit = ReadableUnit(c.unit, std::max({dg.rms, dg.max_abs, c.loo_rms}), &f);
    h << "<tr><td>" << c.name << "</td><td>" << deg << "</td><td>" << c.fit.map().exponents().size()
      << "</td><td>" << c.fit.observations() << "</td><td>" << Significant(f * dg.rms)
      << "</td><td>" << Significant(f * dg.max_abs) << "</td><td>" << Significant(f * c.loo_rms)
      << "</td><td>" << (dg.noise_sigma ? Significant(f * *dg.noise_sigma) : "n/a") << "</td><td>"
      << c.outliers << "</td><td>" << (unit == c.unit ? Html(unit) : unit) << "</td></tr>\n";
  }
  h << "</table>\n";
}

}  // namespace

std::string WriteCalibrationReport(const std::string& dir, const plane::Calibration& cal,
                                   const detect::ManifestDetection& d,
                                   const verdict::Verdict& verdict) {
  const double zoom = std::min(1.0, 900.0 / std::max(1, cal.width));
  const CornerVectors v = Vectors(cal, d);
  cv::Mat a = Frame(cal, zoom), b = Frame(cal, zoom);
  DrawArrows(a, v, v.deviation, zoom, "(a) original distortion: measured corner - best homography",
             " (per corner, at level " + Significant(cal.levels.back()) + ")");
  DrawArrows(
      b, v, v.residual, zoom, "(b) residual after the forward polynomial",
      " (per corner, the mean of its captures at level " + Significant(cal.levels.back()) + ")");
  cv::Mat both;
  cv::vconcat(a, b, both);
  io::WriteImageAtomically((fs::path(dir) / "distortion.png").string(), both);

  std::vector<cv::Mat> hists;
  for (const plane::FittedComponent& c : cal.forward) {
    hists.push_back(Histogram(c.fit.residuals().col(0), c.name + " residual (" + c.unit + ")"));
  }
  cv::Mat hist;
  cv::hconcat(hists, hist);
  io::WriteImageAtomically((fs::path(dir) / "residuals.png").string(), hist);

  double lo = 0, hi = 0;
  const bool with_intensity = cal.Forward("intensity") != nullptr;
  if (with_intensity)
    io::WriteImageAtomically((fs::path(dir) / "vignetting.png").string(),
                             Vignetting(cal, zoom, &lo, &hi));

  double coverage = 0;
  for (const verdict::QualityCheck& c : verdict.checks)
    coverage = c.name == "coverage" ? c.value : coverage;
  io::WriteImageAtomically((fs::path(dir) / "coverage.png").string(),
                           CoverageMap(cal, d, zoom, coverage));
  if (with_intensity)
    io::WriteImageAtomically((fs::path(dir) / "response.png").string(), ResponseCurves(cal, d));
  const std::vector<Figure> overlays = WriteOverlays(dir, d);
  WriteDegreeGrid(dir, cal);

  std::ostringstream h;
  h << "<!doctype html>\n<html><head><meta charset=\"utf-8\"><title>orthocal calibration "
       "report</title>\n"
    << kStyle << "</head><body>\n"
    << "<h1>orthocal calibration report</h1>\n<p>Manifest <code>" << Html(cal.manifest)
    << "</code>: " << d.captures.size() << " captures, " << cal.width << "&times;" << cal.height
    << ", " << cal.bit_depth << "-bit; " << cal.corner_points << " corner points, "
    << cal.observations << " observations, " << cal.levels.size() << " level(s), " << cal.cycles
    << " cycle(s); "
    << (cal.complete ? "complete lattice (tensor basis)" : "incomplete lattice (general basis)")
    << "; intensity from " << Html(cal.intensity_source)
    << (cal.dark_used ? " with the dark frame as level 0" : "") << ".</p>\n"
    << ProvenanceHtml(dir, cal.manifest);
  WriteVerdictTable(h, verdict);
  WriteComponentTable(h, "Forward map: (board_x, board_y, level) &rarr; component", cal.forward);
  WriteComponentTable(h, "Inverse map: (pixel_x, pixel_y, intensity) &rarr; component",
                      cal.inverse);
  h << "<h2>Coverage</h2>\n<p>Where the board's corners are in the frame: the maps are fitted "
       "inside the shaded "
    << "hull and extrapolate outside it.</p>\n<img src=\"coverage.png\" alt=\"coverage of the "
       "frame\">\n";
  h << "<h2>Distortion: before and after</h2>\n<p>(a) Each corner's deviation from the "
       "least-squares homography: "
    << "what the polynomial models. (b) Its residual after the forward fit. Both are per corner, "
       "the mean of its "
    << "captures at the top level; the table's max is over single observations, one component at a "
       "time, so it can be "
    << "larger than the longest arrow. The arrow scales differ and are printed on each panel.</p>\n"
    << "<img src=\"distortion.png\" alt=\"distortion vector plots\">\n"
    << "<h2>Residuals</h2>\n<img src=\"residuals.png\" alt=\"residual histograms\">\n";
  if (with_intensity) {
    h << "<h2>Vignetting</h2>\n<p>The forward intensity of the board's white at the top level, "
         "from "
      << Fixed(lo, 1) << " to " << Fixed(hi, 1)
      << " DN: the vignetting times the response, over the calibrated domain.</p>\n"
      << "<img src=\"vignetting.png\" alt=\"vignetting map\">\n";
  }
  if (with_intensity) {
    h << "<h2>Response</h2>\n<p>The intensity against the level at three corners of the board: the "
         "flats' samples "
      << "(dots, the dark frame as rings at level 0) and the forward intensity polynomial through "
         "them. Its curvature is "
      << "the camera's response; the spread between the corners is the vignetting.</p>\n"
      << "<img src=\"response.png\" alt=\"response curves\">\n";
  }
  WriteDetections(h, "Each capture with the corners found (orange).", overlays);
  h << "<h2>Degree choice</h2>\n<p>Every degree the search tried, by its number of terms and its "
    << "leave-one-tag-out RMS (log scale). The chosen one is red.</p>\n<img src=\"degrees.png\" "
       "alt=\"degree search\">\n";
  WriteOutlierTable(h, "Outliers excluded", "LOO residual", cal.outliers);
  h << "<h2>Captures</h2>\n<table><tr><th>image</th><th>level</th><th>tags</th><th>corners</th></"
       "tr>\n";
  for (const detect::CaptureDetection& c : d.captures) {
    h << "<tr><td>" << Html(c.image) << "</td><td>" << c.level << "</td><td>"
      << c.detection.tags_detected << "</td><td>" << c.detection.corners.size() << "</td></tr>\n";
  }
  h << "</table>\n</body></html>\n";
  const std::string index = (fs::path(dir) / "index.html").string();
  io::WriteFileAtomically(index, h.str());
  return index;
}

}  // namespace orthocal::report
