#pragma once
// What the reports share: number formatting, HTML escaping and the style sheet.

#include <cstdio>
#include <sstream>
#include <string>
#include <vector>

#include "orthocal/model/plane_model.h"

namespace orthocal::report {

// v with `digits` decimals.
inline std::string Fixed(double v, int digits) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", digits, v);
  return buf;
}

inline std::string Html(const std::string& s) {
  std::string o;
  for (char c : s) {
    if (c == '<') o += "&lt;";
    else if (c == '>') o += "&gt;";
    else if (c == '&') o += "&amp;";
    else o += c;
  }
  return o;
}

// The table of excluded observations, under `heading`; `residual` names the residual's column.
// Nothing when there are none.
inline void WriteOutlierTable(std::ostringstream& h, const std::string& heading, const std::string& residual,
                              const std::vector<model::Outlier>& outliers) {
  if (outliers.empty()) return;
  h << "<h2>" << heading << "</h2>\n<table><tr><th>component</th><th>image</th><th>tag</th><th>corner</th>"
    << "<th>" << residual << "</th><th>robust &sigma;</th></tr>\n";
  for (const model::Outlier& o : outliers) {
    h << "<tr><td>" << o.component << "</td><td>" << Html(o.image) << "</td><td>" << o.tag_id << "</td><td>" << o.corner
      << "</td><td>" << Fixed(o.loo_residual, 4) << "</td><td>" << Fixed(o.sigma, 4) << "</td></tr>\n";
  }
  h << "</table>\n";
}

constexpr const char* kStyle =
    "<style>body{font-family:sans-serif;max-width:1000px;margin:2em auto;color:#222}"
    "table{border-collapse:collapse}td,th{border:1px solid #ccc;padding:3px 8px;text-align:right}"
    "th{background:#f3f3f3}td:first-child{text-align:left}img{max-width:100%}"
    ".bar{display:inline-block;height:0.9em;background:#4a7bd0;vertical-align:middle}"
    ".best{background:#2a9d4a}</style>";

}  // namespace orthocal::report
