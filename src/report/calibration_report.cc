#include "orthocal/report/calibration_report.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <sstream>

#include <opencv2/imgproc.hpp>

#include "orthocal/io/atomic_file.h"
#include "drawing.h"
#include "html.h"

namespace orthocal::report {
namespace {

namespace fs = std::filesystem;


struct CornerVectors {
  std::vector<cv::Point2d> at;
  std::vector<cv::Point2d> deviation, residual;
};

// Per distinct corner at the top level: the mean measured pixel against the homography and
// against the forward fit.
CornerVectors Vectors(const calib::Calibration& cal, const detect::ManifestDetection& d) {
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
    const cv::Point2d fitted(cal.forward[0].fit.map().Evaluate(x)[0], cal.forward[1].fit.map().Evaluate(x)[0]);
    v.at.push_back(measured);
    v.deviation.push_back(measured - cv::Point2d(hp.x() / hp.z(), hp.y() / hp.z()));
    v.residual.push_back(measured - fitted);
  }
  return v;
}

void DrawArrows(cv::Mat& panel, const CornerVectors& v, const std::vector<cv::Point2d>& vec, double zoom,
                const std::string& title, const std::string& unit_note) {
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
  cv::putText(band, "arrows x" + (scale >= 1 ? Fixed(scale, 0) : Fixed(scale, 2)) + ", longest " + Fixed(longest, 3) +
                        " px" + unit_note,
              {12, 46}, cv::FONT_HERSHEY_SIMPLEX, 0.45, kInk, 1, cv::LINE_AA);
  cv::vconcat(band, panel, panel);
}

cv::Mat Frame(const calib::Calibration& cal, double zoom) {
  cv::Mat m(static_cast<int>(std::ceil(cal.height * zoom)), static_cast<int>(std::ceil(cal.width * zoom)), CV_8UC3,
            cv::Scalar(255, 255, 255));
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
    const int b = std::clamp(static_cast<int>(std::floor((r[i] + lim) / (2 * lim) * bins)), 0, bins - 1);
    ++count[b];
  }
  const int peak = std::max(1, *std::max_element(count.begin(), count.end()));
  const int x0 = 20, y0 = 180, w = 320, h = 130;
  for (int b = 0; b < bins; ++b) {
    const int bh = count[b] * h / peak;
    cv::rectangle(m, {x0 + b * w / bins, y0 - bh}, {x0 + (b + 1) * w / bins - 1, y0}, kBlue, cv::FILLED);
  }
  cv::line(m, {x0, y0}, {x0 + w, y0}, kInk, 1);
  cv::line(m, {x0 + w / 2, y0}, {x0 + w / 2, y0 + 5}, kInk, 1);
  cv::putText(m, title, {x0, 24}, cv::FONT_HERSHEY_SIMPLEX, 0.5, kInk, 1, cv::LINE_AA);
  cv::putText(m, "-" + Fixed(lim, 4), {x0 - 5, y0 + 20}, cv::FONT_HERSHEY_SIMPLEX, 0.4, kInk, 1, cv::LINE_AA);
  cv::putText(m, "0", {x0 + w / 2 - 4, y0 + 20}, cv::FONT_HERSHEY_SIMPLEX, 0.4, kInk, 1, cv::LINE_AA);
  cv::putText(m, Fixed(lim, 4), {x0 + w - 50, y0 + 20}, cv::FONT_HERSHEY_SIMPLEX, 0.4, kInk, 1, cv::LINE_AA);
  return m;
}

// The forward intensity at the top level, drawn where the board is in the image.
cv::Mat Vignetting(const calib::Calibration& cal, double zoom, double* lo, double* hi) {
  cv::Mat m = Frame(cal, zoom);
  const calib::FittedComponent* in = cal.Forward("intensity");
  if (!in) return m;
  const AxisScaling& s = cal.forward[0].fit.map().scaling();
  const Eigen::Vector2d b0 = (s.center() - s.half_range()).head(2), b1 = (s.center() + s.half_range()).head(2);
  const int n = 120;
  const double top = cal.levels.back();
  std::vector<double> value((n + 1) * (n + 1));
  std::vector<cv::Point2d> pixel((n + 1) * (n + 1));
  *lo = 1e300, *hi = -1e300;
  for (int j = 0; j <= n; ++j) {
    for (int i = 0; i <= n; ++i) {
      const Eigen::Vector3d x(b0.x() + (b1.x() - b0.x()) * i / n, b0.y() + (b1.y() - b0.y()) * j / n, top);
      const int k = j * (n + 1) + i;
      value[k] = in->fit.map().Evaluate(x)[0];
      pixel[k] = {cal.forward[0].fit.map().Evaluate(x)[0] * zoom, cal.forward[1].fit.map().Evaluate(x)[0] * zoom};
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
      const int c = std::clamp(static_cast<int>(255 * (v - *lo) / std::max(1e-12, *hi - *lo)), 0, 255);
      std::vector<cv::Point> quad = {pixel[k], pixel[k + 1], pixel[k + n + 2], pixel[k + n + 1]};
      cv::fillConvexPoly(m, quad, colours.at<cv::Vec3b>(c), cv::LINE_8);
    }
  }
  cv::Mat band(64, m.cols, CV_8UC3, cv::Scalar(255, 255, 255));
  cv::putText(band, "forward intensity at level " + Fixed(top, 3) + ": " + Fixed(*lo, 1) + " to " + Fixed(*hi, 1) + " DN",
              {12, 22}, cv::FONT_HERSHEY_SIMPLEX, 0.5, kInk, 1, cv::LINE_AA);
  for (int i = 0; i < 256; ++i) {
    cv::line(band, {12 + i, 34}, {12 + i, 50}, cv::Scalar(colours.at<cv::Vec3b>(i)), 1);
  }
  cv::putText(band, Fixed(*lo, 1), {274, 48}, cv::FONT_HERSHEY_SIMPLEX, 0.4, kInk, 1, cv::LINE_AA);
  cv::putText(band, "...", {320, 48}, cv::FONT_HERSHEY_SIMPLEX, 0.4, kInk, 1, cv::LINE_AA);
  cv::putText(band, Fixed(*hi, 1) + " DN", {344, 48}, cv::FONT_HERSHEY_SIMPLEX, 0.4, kInk, 1, cv::LINE_AA);
  cv::vconcat(band, m, m);
  return m;
}

cv::Mat DegreePlot(const calib::FittedComponent& c) {
  cv::Mat m(240, 420, CV_8UC3, cv::Scalar(255, 255, 255));
  cv::putText(m, c.name + ": leave-one-tag-out RMS by terms", {12, 22}, cv::FONT_HERSHEY_SIMPLEX, 0.5, kInk, 1, cv::LINE_AA);
  if (c.trials.empty()) return m;
  double lo = 1e300, hi = -1e300;
  int tmax = 1;
  for (const auto& t : c.trials) {
    lo = std::min(lo, std::log10(t.loo_rms)), hi = std::max(hi, std::log10(t.loo_rms));
    tmax = std::max(tmax, t.terms);
  }
  if (hi - lo < 1e-6) hi = lo + 1;
  const int x0 = 50, y0 = 200, w = 350, h = 160;
  cv::line(m, {x0, y0}, {x0 + w, y0}, kInk, 1);
  cv::line(m, {x0, y0}, {x0, y0 - h}, kInk, 1);
  for (const auto& t : c.trials) {
    const cv::Point p(x0 + t.terms * w / tmax, y0 - static_cast<int>((std::log10(t.loo_rms) - lo) / (hi - lo) * h));
    const bool chosen = t.degrees == c.degrees && t.board_total == c.board_total;
    cv::circle(m, p, chosen ? 5 : 2, chosen ? kRed : kBlue, chosen ? 2 : cv::FILLED, cv::LINE_AA);
  }
  cv::putText(m, Fixed(std::pow(10, hi), 4), {2, y0 - h + 4}, cv::FONT_HERSHEY_SIMPLEX, 0.35, kInk, 1, cv::LINE_AA);
  cv::putText(m, Fixed(std::pow(10, lo), 4), {2, y0}, cv::FONT_HERSHEY_SIMPLEX, 0.35, kInk, 1, cv::LINE_AA);
  cv::putText(m, "terms (max " + std::to_string(tmax) + "); red: chosen", {x0, y0 + 22}, cv::FONT_HERSHEY_SIMPLEX, 0.4,
              kInk, 1, cv::LINE_AA);
  return m;
}

}  // namespace

std::string WriteCalibrationReport(const std::string& dir, const calib::Calibration& cal,
                                   const detect::ManifestDetection& d) {
  const double zoom = std::min(1.0, 900.0 / std::max(1, cal.width));
  const CornerVectors v = Vectors(cal, d);
  cv::Mat a = Frame(cal, zoom), b = Frame(cal, zoom);
  DrawArrows(a, v, v.deviation, zoom, "(a) original distortion: measured corner - best homography", "");
  DrawArrows(b, v, v.residual, zoom, "(b) residual after the forward polynomial", "");
  cv::Mat both;
  cv::vconcat(a, b, both);
  io::WriteImageAtomically((fs::path(dir) / "distortion.png").string(), both);

  std::vector<cv::Mat> hists;
  for (const calib::FittedComponent& c : cal.forward) {
    hists.push_back(Histogram(c.fit.residuals().col(0), c.name + " residual (" + c.unit + ")"));
  }
  cv::Mat hist;
  cv::hconcat(hists, hist);
  io::WriteImageAtomically((fs::path(dir) / "residuals.png").string(), hist);

  double lo = 0, hi = 0;
  const bool with_intensity = cal.Forward("intensity") != nullptr;
  if (with_intensity) io::WriteImageAtomically((fs::path(dir) / "vignetting.png").string(), Vignetting(cal, zoom, &lo, &hi));

  std::vector<cv::Mat> plots;
  for (const calib::FittedComponent& c : cal.forward) plots.push_back(DegreePlot(c));
  for (const calib::FittedComponent& c : cal.inverse) plots.push_back(DegreePlot(c));
  cv::Mat row1, row2, grid;
  const size_t half = (plots.size() + 1) / 2;
  std::vector<cv::Mat> r1(plots.begin(), plots.begin() + half), r2(plots.begin() + half, plots.end());
  while (r2.size() < r1.size()) r2.push_back(cv::Mat(r1[0].size(), r1[0].type(), cv::Scalar(255, 255, 255)));
  cv::hconcat(r1, row1);
  cv::hconcat(r2, row2);
  cv::vconcat(row1, row2, grid);
  io::WriteImageAtomically((fs::path(dir) / "degrees.png").string(), grid);

  std::ostringstream h;
  h << "<!doctype html>\n<html><head><meta charset=\"utf-8\"><title>orthocal calibration report</title>\n"
    << kStyle << "</head><body>\n"
    << "<h1>orthocal calibration report</h1>\n<p>Manifest <code>" << Html(cal.manifest) << "</code>: "
    << d.captures.size() << " captures, " << cal.width << "&times;" << cal.height << ", " << cal.bit_depth
    << "-bit; " << cal.corner_points << " corner points, " << cal.observations << " observations, "
    << cal.levels.size() << " level(s), " << cal.cycles << " cycle(s); "
    << (cal.complete ? "complete lattice (tensor basis)" : "incomplete lattice (general basis)")
    << "; intensity from " << Html(cal.intensity_source) << (cal.dark_used ? " with the dark frame as level 0" : "")
    << ".</p>\n";
  auto table = [&](const char* title, const std::vector<calib::FittedComponent>& comps) {
    h << "<h2>" << title << "</h2>\n<table><tr><th>component</th><th>degrees</th><th>terms</th><th>observations</th>"
      << "<th>RMS</th><th>max</th><th>LOO RMS</th><th>noise &sigma;&#770;</th><th>outliers</th><th>unit</th></tr>\n";
    for (const calib::FittedComponent& c : comps) {
      const ComponentDiagnostics& dg = c.fit.diagnostics()[0];
      const std::string deg = calib::DegreesLabel(c.degrees, c.board_total);
      h << "<tr><td>" << c.name << "</td><td>" << deg << "</td><td>" << c.fit.map().exponents().size() << "</td><td>"
        << c.fit.observations() << "</td><td>" << Fixed(dg.rms, 5) << "</td><td>" << Fixed(dg.max_abs, 5) << "</td><td>"
        << Fixed(c.loo_rms, 5) << "</td><td>" << (dg.noise_sigma ? Fixed(*dg.noise_sigma, 5) : "n/a") << "</td><td>"
        << c.outliers << "</td><td>" << Html(c.unit) << "</td></tr>\n";
    }
    h << "</table>\n";
  };
  table("Forward map: (board_x, board_y, level) &rarr; component", cal.forward);
  table("Inverse map: (pixel_x, pixel_y, intensity) &rarr; component", cal.inverse);
  h << "<h2>Distortion: before and after</h2>\n<p>(a) Each corner's deviation from the least-squares homography: "
    << "what the polynomial models. (b) Its residual after the forward fit. The arrow scales differ and are printed "
    << "on each panel.</p>\n<img src=\"distortion.png\" alt=\"distortion vector plots\">\n"
    << "<h2>Residuals</h2>\n<img src=\"residuals.png\" alt=\"residual histograms\">\n";
  if (with_intensity) {
    h << "<h2>Vignetting</h2>\n<p>The forward intensity of the board's white at the top level, from " << Fixed(lo, 1)
      << " to " << Fixed(hi, 1) << " DN: the vignetting times the response, over the calibrated domain.</p>\n"
      << "<img src=\"vignetting.png\" alt=\"vignetting map\">\n";
  }
  h << "<h2>Degree choice</h2>\n<p>Every degree the search tried, by its number of terms and its "
    << "leave-one-tag-out RMS (log scale). The chosen one is red.</p>\n<img src=\"degrees.png\" alt=\"degree search\">\n";
  WriteOutlierTable(h, "Outliers excluded", "LOO residual", cal.outliers);
  h << "<h2>Captures</h2>\n<table><tr><th>image</th><th>level</th><th>tags</th><th>corners</th></tr>\n";
  for (const detect::CaptureDetection& c : d.captures) {
    h << "<tr><td>" << Html(c.image) << "</td><td>" << c.level << "</td><td>" << c.detection.tags_detected << "</td><td>"
      << c.detection.corners.size() << "</td></tr>\n";
  }
  h << "</table>\n</body></html>\n";
  const std::string index = (fs::path(dir) / "index.html").string();
  io::WriteFileAtomically(index, h.str());
  return index;
}

}  // namespace orthocal::report
