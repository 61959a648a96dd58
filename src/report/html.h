#pragma once
// What the reports share: number formatting, HTML escaping and the style sheet.

#include <cstdio>
#include <string>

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

constexpr const char* kStyle =
    "<style>body{font-family:sans-serif;max-width:1000px;margin:2em auto;color:#222}"
    "table{border-collapse:collapse}td,th{border:1px solid #ccc;padding:3px 8px;text-align:right}"
    "th{background:#f3f3f3}td:first-child{text-align:left}img{max-width:100%}"
    ".bar{display:inline-block;height:0.9em;background:#4a7bd0;vertical-align:middle}"
    ".best{background:#2a9d4a}</style>";

}  // namespace orthocal::report
