#pragma once
// The comparison report: index.html with each table of `orthocal compare` and, beside each
// method, a bar of its held-out RMS (longest = worst; green = best of its kind).

#include <string>

#include "orthocal/compare/comparison.h"

namespace orthocal::report {

// Writes `dir`/index.html (the folder is created if missing) through a temporary file and a
// rename, and returns its path.
std::string WriteComparisonReport(const std::string& dir, const compare::Comparison& comparison);

}  // namespace orthocal::report
