#include "orthocal/report/comparison_report.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <sstream>

#include "html.h"
#include "orthocal/io/atomic_file.h"

namespace orthocal::report {
namespace {

// OpenCV's flag names in a note, in words (the flags themselves stay in the cell's tooltip).
std::string ReadableNote(const std::string& note) {
  static const std::pair<const char*, const char*> kWords[] = {
      {"CALIB_USE_INTRINSIC_GUESS", "focal length from a guess"},
      {"CALIB_FIX_PRINCIPAL_POINT", "principal point fixed"},
      {"CALIB_FIX_ASPECT_RATIO", "aspect ratio fixed"},
      {"CALIB_RATIONAL_MODEL", "rational model"},
      {"CALIB_THIN_PRISM_MODEL", "thin prism"},
      {"CALIB_USE_LU", "LU solver"},
      {"CALIB_FIX_SKEW", "no skew"},
      {"CALIB_RECOMPUTE_EXTRINSIC", "poses recomputed"},
      {"CALIB_FIX_K3", "k3 fixed"},
      {"CALIB_ZERO_TANGENT_DIST", "no tangential distortion"},
      {"CALIB_CHECK_COND", "condition checked"}};
  std::string out = note;
  for (size_t at = out.find("fisheye::"); at != std::string::npos; at = out.find("fisheye::", at))
    out.erase(at, 9);
  for (const auto& [flag, words] : kWords) {
    for (size_t at = out.find(flag); at != std::string::npos; at = out.find(flag, at)) {
      // Only whole flag names ("CALIB_FIX_K3" is not in "CALIB_FIX_K3X").
      const size_t end = at + std::string(flag).size();
      if (end < out.size() &&
          (std::isalnum(static_cast<unsigned char>(out[end])) || out[end] == '_')) {
        at = end;
        continue;
      }
      out.replace(at, end - at, words);
      at += std::string(words).size();
    }
  }
  // "A | B", "A|B" -> "A, B".
  for (size_t at = out.find('|'); at != std::string::npos; at = out.find('|', at)) {
    size_t begin = at, end = at + 1;
    while (begin > 0 && out[begin - 1] == ' ') --begin;
    while (end < out.size() && out[end] == ' ') ++end;
    out.replace(begin, end - begin, ", ");
    at = begin + 2;
  }
  return out;
}

void Table(std::ostringstream& h, const compare::Comparison& c, const std::string& kind,
           const std::string& title) {
  std::vector<const compare::ComparisonRow*> rows;
  double worst = 0, best = INFINITY;
  for (const compare::ComparisonRow& r : c.rows) {
    if (r.kind != kind) continue;
    rows.push_back(&r);
    if (r.error.empty() && r.heldout_points > 0) {
      worst = std::max(worst, r.heldout_rms);
      best = std::min(best, r.heldout_rms);
    }
  }
  if (rows.empty()) return;
  const std::string unit = rows.front()->unit;
  const int digits = kind == "geometry" ? 4 : 3;
  const bool outside = kind == "geometry" && !c.multi_pose;
  h << "<h2>" << Html(title) << "</h2>\n<table><tr><th>method</th><th>params</th><th>fit RMS ("
    << unit << ")</th><th>held-out RMS (" << unit << ")</th><th>held-out max (" << unit << ")</th>"
    << (outside ? "<th>outside RMS (" + unit + ")</th>" : std::string()) << "<th>fit ms</th>"
    << "<th style=\"text-align:left\">held-out RMS (bar: 200 px = " << Fixed(worst, digits) << " "
    << unit << ")</th><th style=\"text-align:left\">notes</th></tr>\n";
  for (const compare::ComparisonRow* r : rows) {
    h << "<tr><td>" << Html(r->method) << "</td>";
    if (!r->error.empty()) {
      h << "<td colspan=\"" << (outside ? 7 : 6)
        << "\" style=\"text-align:left\">failed: " << Html(r->error) << "</td><td></td></tr>\n";
      continue;
    }
    const int width = worst > 0 && r->heldout_points > 0
                          ? static_cast<int>(std::lround(200.0 * r->heldout_rms / worst))
                          : 0;
    const bool held = r->heldout_points > 0;
    h << "<td>" << r->params << "</td><td>" << Fixed(r->fit_rms, digits) << "</td><td>"
      << (held ? Fixed(r->heldout_rms, digits) : "-") << "</td><td>"
      << (held ? Fixed(r->heldout_max, digits) : "-") << "</td>";
    if (outside)
      h << "<td>" << (r->outside_points ? Fixed(r->outside_rms, digits) : "-") << "</td>";
    h << "<td>" << Fixed(r->fit_ms, 1) << "</td><td style=\"text-align:left\"><span class=\"bar"
      << (held && r->heldout_rms == best ? " best" : "") << "\" style=\"width:" << width
      << "px\"></span></td><td style=\"text-align:left\" title=\"" << Html(r->note) << "\">"
      << Html(ReadableNote(r->note));
    if (r->intrinsics) {
      h << "<br>fx " << Fixed((*r->intrinsics)[0], 2) << ", fy " << Fixed((*r->intrinsics)[1], 2)
        << ", cx " << Fixed((*r->intrinsics)[2], 2) << ", cy " << Fixed((*r->intrinsics)[3], 2)
        << "; dist";
      for (double d : r->dist) h << " " << Fixed(d, 5);
    }
    h << "</td></tr>\n";
  }
  h << "</table>\n";
}

}  // namespace

std::string WriteComparisonReport(const std::string& dir, const compare::Comparison& c) {
  std::ostringstream h;
  h << "<!doctype html>\n<html><head><meta charset=\"utf-8\"><title>orthocal comparison</title>\n"
    << kStyle << "</head><body>\n<h1>orthocal comparison</h1>\n<p>Manifest <code>"
    << Html(c.manifest) << "</code>: " << c.captures << " capture(s), " << c.width << "&times;"
    << c.height << ", " << c.tags << " tags (or chessboard corners), " << c.observations
    << " corner observations, "
    << (c.multi_pose ? std::to_string(c.views) + " views, folded by view" : "one pose") << ".</p>\n"
    << "<p>Every figure is measured on points the method was not fitted to: geometry " << c.folds
    << "-fold by tag (the same folds for every method), the error being the distance in px from "
       "the observed corner; "
    << "photometry leave-one-level-out, the error being 100&middot;(recovered level &minus; true "
       "level)/true level. "
    << "Fit RMS and fit time are those of the fit to every point. "
    << (c.multi_pose ? ""
                     : "Held-out RMS is over the held-out corners inside the training corners' "
                       "hull; outside RMS over "
                       "those beyond it, where every method extrapolates. ")
    << "See docs/comparison.md for the methods and flags.</p>\n"
    << ProvenanceHtml(dir, c.manifest);
  Table(h, c, "geometry", "Geometry");
  std::string levels;
  for (double l : c.heldout_levels) levels += (levels.empty() ? "" : ", ") + Fixed(l, 3);
  Table(h, c, "photometry", "Photometry (held-out levels " + levels + ")");
  for (const std::string& n : c.notes) h << "<p>Note: " << Html(n) << "</p>\n";
  h << "</body></html>\n";
  const std::string index = (std::filesystem::path(dir) / "index.html").string();
  io::WriteFileAtomically(index, h.str());
  return index;
}

}  // namespace orthocal::report
