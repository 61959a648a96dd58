#pragma once
// Helpers shared by the tests: error capture and seeded random lattices.

#include <algorithm>
#include <random>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "orthocal/core/error.h"

namespace orthocal::testing {

// The message of the error (InputError or NumericalFailure) that f throws, or "(no error)".
template <typename F>
std::string ErrorOf(F&& f) {
  try {
    f();
  } catch (const Error& e) {  // InputError or NumericalFailure
    return e.what();
  }
  return "(no error)";
}

// `count` distinct values, unevenly spaced in [lo, hi], ascending.
inline std::vector<double> RandomAxisValues(std::mt19937_64& rng, int count, double lo, double hi) {
  std::uniform_real_distribution<double> uniform(lo, hi);
  std::vector<double> v;
  while (static_cast<int>(v.size()) < count) {
    const double candidate = uniform(rng);
    if (std::find(v.begin(), v.end(), candidate) == v.end()) v.push_back(candidate);
  }
  std::sort(v.begin(), v.end());
  return v;
}

// `count` values near an even spacing of [lo, hi], each moved by up to `jitter` of the step: an
// irregular lattice axis like a real target's, never two values nearly equal.
inline std::vector<double> JitteredAxisValues(std::mt19937_64& rng, int count, double lo, double hi,
                                              double jitter = 0.3) {
  std::uniform_real_distribution<double> uniform(-jitter, jitter);
  const double step = count > 1 ? (hi - lo) / (count - 1) : 0.0;
  std::vector<double> v(count);
  for (int i = 0; i < count; ++i) v[i] = lo + step * (i + uniform(rng));
  return v;
}

// Every node of the Cartesian product of axis_values, first axis fastest, one per row.
inline Eigen::MatrixXd CartesianLattice(const std::vector<std::vector<double>>& axis_values) {
  Eigen::Index n = 1;
  for (const auto& v : axis_values) n *= static_cast<Eigen::Index>(v.size());
  const int dims = static_cast<int>(axis_values.size());
  Eigen::MatrixXd points(n, dims);
  for (Eigen::Index row = 0; row < n; ++row) {
    Eigen::Index rest = row;
    for (int j = 0; j < dims; ++j) {
      const Eigen::Index size = static_cast<Eigen::Index>(axis_values[j].size());
      points(row, j) = axis_values[j][rest % size];
      rest /= size;
    }
  }
  return points;
}

}  // namespace orthocal::testing
