#pragma once
// Seeded normal deviates that are the same on every platform.
//
// std::normal_distribution may produce different streams in different standard libraries, so
// orthocal draws its own: std::mt19937_64 (whose output the standard fixes) feeds the Marsaglia
// polar method implemented here. The same seed gives the same numbers everywhere.

#include <cstdint>
#include <random>

namespace orthocal::sim {

class GaussianNoise {
 public:
  explicit GaussianNoise(std::uint64_t seed) : engine_(seed) {}
  // Uniform on [0, 1), 53 random bits.
  double Uniform();
  // Standard normal.
  double Normal();
  // Normal with the given mean and standard deviation.
  double Normal(double mean, double sigma) { return mean + sigma * Normal(); }

 private:
  std::mt19937_64 engine_;
  bool has_spare_ = false;
  double spare_ = 0.0;
};

}  // namespace orthocal::sim
