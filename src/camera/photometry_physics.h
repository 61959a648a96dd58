#pragma once
// The physics of a camera's brightness, as a structure for the level over the frame where the
// samples are too thin for a joint polynomial in (pixel, intensity). A camera records
// I = f(L · V(x)): the response f of the level L times the vignetting V at the pixel. So
// L = f⁻¹(I) / V(x), and
//
//   log L = a(log I) + b(x, y),
//
// a 1-D polynomial in the log intensity (the log inverse response: a gamma curve is a line) and
// a 2-D one over the frame (the log of 1 / V), with no cross terms. With the level ratios known,
// two levels determine both: at a pixel the two intensities differ by the known log ratio of
// the levels, and vignetting spreads each level over many intensities, so a's shape is tied
// across the intensity range. The fit is linear: the orthonormal estimator on the exponent set
// {x^i y^j : i + j ≤ d} ∪ {t^k : k ≤ K} in (pixel_x, pixel_y, t = log I), which is downward
// closed. Private to the camera module.

#include <optional>
#include <vector>

#include "orthocal/core/polynomial_map.h"

namespace orthocal::camera {

// A white sample of a flat or a white gap: its view, pixel, intensity (DN) and level.
struct PhotometrySample {
  int view = 0;
  double x = 0, y = 0, intensity = 0, level = 0;
};

struct SeparableLevel {
  PolynomialMap log_level;  // over (pixel_x, pixel_y, log intensity)
  int pixel_degree = 0, intensity_degree = 0;
  double Level(double x, double y, double intensity) const;
};

// The terms of a separable level of these degrees.
int SeparableTerms(int pixel_degree, int intensity_degree);

// The separable level fitted to the samples `use` selects (every sample's intensity > 0);
// throws NumericalFailure when they cannot support the degrees.
SeparableLevel FitSeparableLevel(const std::vector<PhotometrySample>& samples,
                                 const std::vector<bool>& use, int pixel_degree,
                                 int intensity_degree);

// Samples of a separable level that fill its domain: at each of the given samples' pixels
// (every `stride`-th), `per_pixel` intensities spread over the range of those samples, those whose
// level lies within [level_min, level_max] widened by 5 %. For the joint polynomial that stands
// for it in calib.json.
std::vector<PhotometrySample> DenseSamples(const SeparableLevel& s,
                                           const std::vector<PhotometrySample>& samples,
                                           double level_min, double level_max, int stride,
                                           int per_pixel);

}  // namespace orthocal::camera
