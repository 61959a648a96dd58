#pragma once
// What both undistorters share (module-private): the map builder, the photometric maps and the
// check of an image against the calibration.

#include <functional>
#include <utility>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "orthocal/core/polynomial_map.h"
#include "orthocal/correct/undistort.h"

namespace orthocal::correct {

// A polynomial in the first two (scaled) inputs of a component, its third input fixed:
// p(t1, t2) = Σ a[i + (n1+1)·j] t1^i t2^j.
struct Poly2 {
  int n1 = 0, n2 = 0;
  std::vector<double> a;
  double c1 = 0, h1 = 1, c2 = 0, h2 = 1;
  double at(int i, int j) const { return a[i + (n1 + 1) * j]; }
};

// The terms of `map` whose third exponent is `power`, weighted by nothing (power ≥ 0), or every
// term weighted by t3^e3 (power < 0): with t3 the scaled third input, the map at that input.
Poly2 Collapse(const PolynomialMap& map, double t3, int power);
// p at unscaled inputs (x1, x2), by Horner in each.
double Evaluate(const Poly2& p, double x1, double x2);

// Fills remap's fixed-point maps (CV_16SC2 + CV_16UC1), and the float maps when `keep_float`,
// of a smooth map output pixel (i, v) → source pixel given by `exact`: exact at nodes 12 px
// apart, the separable bicubic through them elsewhere. Pixels of row v outside interval(v) =
// [first, last] get source −1 (remap's border, the fill) and 0 in `inside` (255 elsewhere;
// `inside` may be null).
// With `source_mask` (CV_8UC1 of the source frame), `inside` is also 0 where the nearest source
// pixel is off the frame or 0 in the mask, and those pixels of the intervals are counted.
struct MaskCounts {
  int off_frame = 0, masked = 0;
};
MaskCounts BuildSmoothMaps(cv::Size size, const std::function<Eigen::Vector2d(int, int)>& exact,
                           const std::function<std::pair<int, int>(int)>& interval, bool keep_float,
                           cv::Mat* map_x, cv::Mat* map_y, cv::Mat* inside, cv::Mat* fixed_xy,
                           cv::Mat* fixed_frac, const cv::Mat* source_mask = nullptr);

// The level maps of `level_map` (inputs pixel_x, pixel_y, intensity) at the source position of
// every output pixel of remap's fixed-point maps.
LevelMaps BuildLevelMaps(const PolynomialMap& level_map, const cv::Mat& fixed_xy,
                         const cv::Mat& fixed_frac);
// Photometric correction of an 8- or 16-bit image in one pass: the bilinear sample at each output
// pixel's source (as remap's), then the level by Horner in intensity. Pixels outside `inside`
// or the frame are `fill`; so are intensities beyond [intensity_min, intensity_max] widened by 5 %
// of the range, which are counted in `outside_intensity`.
cv::Mat ApplyLevelMaps(const cv::Mat& image, const cv::Mat& fixed_xy, const cv::Mat& fixed_frac,
                       const cv::Mat& inside, const LevelMaps& maps, double intensity_min,
                       double intensity_max, double fill, int* outside_intensity);

// Throws InputError unless `image` is width × height and 8- or 16-bit.
void CheckImage(const cv::Mat& image, int width, int height);

}  // namespace orthocal::correct
