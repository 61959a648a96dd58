#pragma once
// Runs the registered benchmarks and then prints time ratios between named pairs measured in the
// same process, which is what docs/performance.md records: absolute times on a shared machine
// drift, ratios much less.

#include <string>
#include <vector>

namespace orthocal::bench {

struct Ratio {
  std::string label;
  std::string numerator;    // benchmark name, e.g. "Fit/ceres/paper"
  std::string denominator;  // its baseline
};

// Call from main() after benchmark registration. Returns the process exit code.
int RunWithRatios(int argc, char** argv, const std::vector<Ratio>& ratios);

}  // namespace orthocal::bench
