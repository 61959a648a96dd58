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

// The detector sweeps' scene around a target (JSON text): 800 × 640, a pinhole (fx 640) or a
// Kannala–Brandt fisheye (fx 285) at `distance`, vignetting, gamma 2.2, read and shot noise,
// blur 0.7 px, rendered at `supersample`².
inline std::string SweepSceneJson(const std::string& target, bool fisheye, double distance,
                                  int supersample) {
  const std::string camera =
      fisheye
          ? R"("width": 800, "height": 640, "fx": 285, "fy": 285.5, "cx": 401.3, "cy": 318.2,
           "model": "kannala_brandt", "k1": 0.02, "k2": -0.01, "k3": 0.004, "k4": -0.001)"
          : R"("width": 800, "height": 640, "fx": 640, "fy": 640.5, "cx": 401.3, "cy": 318.2, "model": "pinhole")";
  return R"({"target": )" + target + R"(, "camera": {)" + camera + R"(},
    "pose": {"distance": )" +
         std::to_string(distance) + R"(},
    "levels": [1.0],
    "vignetting": {"v2": -0.3},
    "response": {"model": "gamma", "gamma": 2.2, "gain": 225, "dark": 7},
    "noise": {"read": 1.5, "electrons_per_dn": 6, "seed": 5},
    "blur_sigma": 0.7, "supersample": )" +
         std::to_string(supersample) + "}";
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
