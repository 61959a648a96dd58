#include "orthocal/core/robust_statistics.h"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <utility>

namespace orthocal {

double Median(std::vector<double> values) {
  if (values.empty()) return 0;
  const size_t h = values.size() / 2;
  std::nth_element(values.begin(), values.begin() + static_cast<std::ptrdiff_t>(h), values.end());
  double m = values[h];
  if (values.size() % 2 == 0) {
    m = 0.5 *
        (m + *std::max_element(values.begin(), values.begin() + static_cast<std::ptrdiff_t>(h)));
  }
  return m;
}

double UpperMedian(std::vector<double> values) {
  if (values.empty()) return 0;
  const size_t h = values.size() / 2;
  std::nth_element(values.begin(), values.begin() + static_cast<std::ptrdiff_t>(h), values.end());
  return values[h];
}

double MadSigma(const std::vector<double>& values) {
  std::vector<double> a(values.size());
  for (size_t i = 0; i < values.size(); ++i) a[i] = std::abs(values[i]);
  return kMadToSigma * UpperMedian(std::move(a));
}

double MadSpread(const std::vector<double>& values, double centre) {
  std::vector<double> a(values.size());
  for (size_t i = 0; i < values.size(); ++i) a[i] = std::abs(values[i] - centre);
  return kMadToSigma * UpperMedian(std::move(a));
}

}  // namespace orthocal
