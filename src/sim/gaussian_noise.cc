#include "orthocal/sim/gaussian_noise.h"

#include <cmath>

namespace orthocal::sim {

double GaussianNoise::Uniform() { return static_cast<double>(engine_() >> 11) * 0x1.0p-53; }

double GaussianNoise::Normal() {
  if (has_spare_) {
    has_spare_ = false;
    return spare_;
  }
  double u, v, s;
  do {
    u = 2.0 * Uniform() - 1.0;
    v = 2.0 * Uniform() - 1.0;
    s = u * u + v * v;
  } while (s >= 1.0 || s == 0.0);
  const double factor = std::sqrt(-2.0 * std::log(s) / s);
  spare_ = v * factor;
  has_spare_ = true;
  return u * factor;
}

}  // namespace orthocal::sim
