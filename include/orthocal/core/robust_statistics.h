#pragma once
// Robust statistics: medians and the median-absolute-deviation estimate of a normal σ, for every
// outlier test and robust spread in orthocal (the plane fit, the camera fit, the photometry, the
// captures' screening, the detector's checks).

#include <vector>

namespace orthocal {

// 1 / Φ⁻¹(3/4): the median absolute deviation of a normal variable, times this, is its σ.
constexpr double kMadToSigma = 1.4826;

// The median; for an even count the mean of the two middle values. 0 for no values.
double Median(std::vector<double> values);

// The upper median: the value at index n / 2 of the sorted values (for an even count the larger
// middle value). 0 for no values. The outlier tests use it: it is one of the values, never a
// mean of two.
double UpperMedian(std::vector<double> values);

// σ of values centred on zero (residuals): kMadToSigma × the upper median of |v|. 0 for none.
double MadSigma(const std::vector<double>& values);

// σ of values about their own centre: kMadToSigma × the upper median of |v − centre|. 0 for none.
double MadSpread(const std::vector<double>& values, double centre);

}  // namespace orthocal
