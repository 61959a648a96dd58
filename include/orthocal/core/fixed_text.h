#pragma once
// Numbers as the text of messages, reports and summaries.

#include <cstdio>
#include <string>

namespace orthocal {

// v with `digits` decimals ("%.*f"): Fixed(0.12345, 3) == "0.123".
inline std::string Fixed(double v, int digits) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", digits, v);
  return buf;
}

}  // namespace orthocal
