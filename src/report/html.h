#pragma once
// What the reports share: number formatting, HTML escaping and the style sheet.

#include <cstdio>
#include <filesystem>
#include <sstream>
#include <string>
#include <vector>

#include "orthocal/core/fixed_text.h"
#include "orthocal/io/atomic_file.h"
#include "orthocal/model/plane_model.h"
#include "orthocal/verdict/quality_verdict.h"

namespace orthocal::report {

inline std::string Html(const std::string& s) {
  std::string o;
  for (char c : s) {
    if (c == '<')
      o += "&lt;";
    else if (c == '>')
      o += "&gt;";
    else if (c == '&')
      o += "&amp;";
    else
      o += c;
  }
  return o;
}

// v with 4 significant digits ("0.02582", "1.428", "4.456e-05").
inline std::string Significant(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.4g", v);
  return buf;
}

// A unit readable at the size of `largest`: metres or millimetres below a millimetre become µm,
// metres below a metre mm. *factor is what to multiply values in `unit` by.
inline std::string ReadableUnit(const std::string& unit, double largest, double* factor) {
  *factor = 1;
  if (unit == "m" && largest < 1e-3) {
    *factor = 1e6;
    return "&micro;m";
  }
  if (unit == "m" && largest < 1) {
    *factor = 1e3;
    return "mm";
  }
  if (unit == "mm" && largest < 1) {
    *factor = 1e3;
    return "&micro;m";
  }
  return unit;
}

// What produced a report: orthocal's version, the date (UTC; SOURCE_DATE_EPOCH when set, for
// byte-identical reports), and the command line, which the command-line tool records here.
inline std::string& CommandLine() {
  static std::string line;
  return line;
}
std::string ProvenanceHtml(const std::string& report_dir, const std::string& manifest);

// A page's end: its notes (if any) as a list, then the closing tags; written to dir/index.html,
// whose path it returns.
inline std::string FinishPage(std::ostringstream* h, const std::string& dir,
                              const std::vector<std::string>& notes) {
  if (!notes.empty()) {
    *h << "<h2>Notes</h2>\n<ul>\n";
    for (const std::string& n : notes) *h << "<li>" << Html(n) << "</li>\n";
    *h << "</ul>\n";
  }
  *h << "</body></html>\n";
  const std::string index = (std::filesystem::path(dir) / "index.html").string();
  io::WriteFileAtomically(index, h->str());
  return index;
}

// The verdict's checks as a table (docs/calibration.md, "The verdict").
inline void WriteVerdictTable(std::ostringstream& h, const verdict::Verdict& v) {
  h << "<h2>Verdict: <span class=\"" << v.status << "\">" << v.status << "</span></h2>\n"
    << "<p>Each check against its threshold; the verdict is the worst (docs/calibration.md, \"The "
       "verdict\").</p>\n"
    << "<table><tr><th>check</th><th>status</th><th>figure</th><th "
       "style=\"text-align:left\">threshold</th><th style=\"text-align:left\">what it found"
    << "</th></tr>\n";
  for (const verdict::QualityCheck& c : v.checks) {
    if (c.status == "n/a") continue;
    const std::string figure = c.unit == "fraction" ? Significant(100 * c.value) + " %"
                                                    : Significant(c.value) + " " + Html(c.unit);
    h << "<tr><td>" << c.name << "</td><td class=\"" << c.status << "\">" << c.status << "</td><td>"
      << figure << "</td><td style=\"text-align:left\">" << Html(c.threshold)
      << "</td><td style=\"text-align:left\">" << Html(c.detail) << "</td></tr>\n";
  }
  h << "</table>\n";
}

// The table of excluded observations, under `heading`; `residual` names the residual's column.
// Nothing when there are none.
inline void WriteOutlierTable(std::ostringstream& h, const std::string& heading,
                              const std::string& residual,
                              const std::vector<model::Outlier>& outliers) {
  if (outliers.empty()) return;
  h << "<h2>" << heading
    << "</h2>\n<table><tr><th>component</th><th>image</th><th>tag</th><th>corner</th>"
    << "<th>" << residual << "</th><th>robust &sigma;</th></tr>\n";
  for (const model::Outlier& o : outliers) {
    h << "<tr><td>" << o.component << "</td><td>" << Html(o.image) << "</td><td>" << o.tag_id
      << "</td><td>" << o.corner << "</td><td>" << Fixed(o.loo_residual, 4) << "</td><td>"
      << Fixed(o.sigma, 4) << "</td></tr>\n";
  }
  h << "</table>\n";
}

// An image written beside the report, and its caption.
struct Figure {
  std::string file, caption;
};

// The detections' thumbnails under "Detections", after the paragraph `intro`. Nothing when there
// are none.
inline void WriteDetections(std::ostringstream& h, const std::string& intro,
                            const std::vector<Figure>& thumbs) {
  if (thumbs.empty()) return;
  h << "<h2>Detections</h2>\n<p>" << intro << "</p>\n<div class=\"thumbs\">\n";
  for (const Figure& t : thumbs) {
    h << "<figure style=\"display:inline-block;margin:4px\"><img src=\"" << t.file
      << "\" alt=\"detections\"><figcaption>" << Html(t.caption) << "</figcaption></figure>\n";
  }
  h << "</div>\n";
}

constexpr const char* kStyle =
    "<style>body{font-family:sans-serif;max-width:1200px;margin:2em auto;color:#222}"
    "table{border-collapse:collapse}td,th{border:1px solid #ccc;padding:3px 8px;text-align:right}"
    "th{background:#f3f3f3}td:first-child{text-align:left}img{max-width:100%}"
    ".bar{display:inline-block;height:0.9em;background:#4a7bd0;vertical-align:middle}"
    ".best{background:#2a9d4a}.pass{color:#1f7a3a;font-weight:bold}.warn{color:#b36b00;font-weight:"
    "bold}"
    ".fail{color:#c0262d;font-weight:bold}.thumbs "
    "img{width:240px;margin:2px}.prov{color:#666;font-size:90%}</style>";

}  // namespace orthocal::report
