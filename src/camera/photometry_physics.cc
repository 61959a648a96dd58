#include "photometry_physics.h"

#include <algorithm>
#include <cmath>

#include "orthocal/core/error.h"
#include "orthocal/core/exponent_set.h"
#include "orthocal/core/scattered_fit.h"

namespace orthocal::camera {

double SeparableLevel::Level(double x, double y, double intensity) const {
  if (!(intensity > 0)) return 0.0;
  const Eigen::Vector3d in(x, y, std::log(intensity));
  return std::exp(log_level.Evaluate(in)[0]);
}

int SeparableTerms(int pixel_degree, int intensity_degree) {
  return (pixel_degree + 1) * (pixel_degree + 2) / 2 + intensity_degree;
}

SeparableLevel FitSeparableLevel(const std::vector<PhotometrySample>& samples,
                                 const std::vector<bool>& use, int pixel_degree,
                                 int intensity_degree) {
  std::vector<MultiIndex> terms;
  for (int j = 0; j <= pixel_degree; ++j) {
    for (int i = 0; i + j <= pixel_degree; ++i) terms.push_back({i, j, 0});
  }
  for (int k = 1; k <= intensity_degree; ++k) terms.push_back({0, 0, k});
  int n = 0;
  for (size_t i = 0; i < samples.size(); ++i) n += use[i] ? 1 : 0;
  Eigen::MatrixXd x(n, 3), z(n, 1);
  int row = 0;
  for (size_t i = 0; i < samples.size(); ++i) {
    if (!use[i]) continue;
    const PhotometrySample& s = samples[i];
    if (!(s.intensity > 0) || !(s.level > 0))
      throw NumericalFailure("a photometry sample at or below zero has no logarithm");
    x.row(row) << s.x, s.y, std::log(s.intensity);
    z(row, 0) = std::log(s.level);
    ++row;
  }
  ScatteredFitOptions options;
  options.input_names = {"pixel_x", "pixel_y", "log_intensity"};
  options.output_names = {"log_level"};
  SeparableLevel out;
  out.log_level =
      FitScattered(ExponentSet::DownwardClosed(3, terms), x, z, AxisScaling::FromPoints(x), options)
          .map;
  out.pixel_degree = pixel_degree;
  out.intensity_degree = intensity_degree;
  return out;
}

std::vector<PhotometrySample> DenseSamples(const SeparableLevel& s,
                                           const std::vector<PhotometrySample>& samples,
                                           double level_min, double level_max, int stride,
                                           int per_pixel) {
  double lo = std::numeric_limits<double>::infinity(), hi = 0;
  for (const PhotometrySample& p : samples)
    lo = std::min(lo, p.intensity), hi = std::max(hi, p.intensity);
  std::vector<PhotometrySample> out;
  for (size_t i = 0; i < samples.size(); i += static_cast<size_t>(std::max(1, stride))) {
    const PhotometrySample& p = samples[i];
    for (int k = 0; k < per_pixel; ++k) {
      const double intensity = lo + (hi - lo) * (k + 0.5) / per_pixel;
      const double level = s.Level(p.x, p.y, intensity);
      if (level < 0.95 * level_min || level > 1.05 * level_max) continue;
      out.push_back({p.view, p.x, p.y, intensity, level});
    }
  }
  return out;
}

}  // namespace orthocal::camera
