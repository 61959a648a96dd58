#include "orthocal/core/lattice.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <string>

#include "orthocal/core/error.h"

namespace orthocal {

LatticeStructure AnalyzeLattice(const Eigen::MatrixXd& points) {
  if (points.rows() == 0) throw InputError("lattice: no points");
  for (Eigen::Index n = 0; n < points.rows(); ++n) {
    for (Eigen::Index j = 0; j < points.cols(); ++j) {
      if (!std::isfinite(points(n, j))) {
        throw InputError("lattice: point " + std::to_string(n) + " has a non-finite coordinate " +
                         "along axis " + std::to_string(j + 1) + "; remove it or fix its source");
      }
    }
  }
  const int dims = static_cast<int>(points.cols());
  LatticeStructure s;
  s.axis_values.resize(dims);
  for (int j = 0; j < dims; ++j) {
    std::vector<double> v(points.col(j).data(), points.col(j).data() + points.rows());
    std::sort(v.begin(), v.end());
    v.erase(std::unique(v.begin(), v.end()), v.end());
    s.axis_values[j] = std::move(v);
  }
  std::map<std::vector<double>, int> index;
  std::vector<std::vector<double>> nodes;
  s.node_of_point.resize(points.rows());
  for (Eigen::Index n = 0; n < points.rows(); ++n) {
    std::vector<double> key(dims);
    for (int j = 0; j < dims; ++j) key[j] = points(n, j);
    auto [it, inserted] = index.emplace(key, static_cast<int>(nodes.size()));
    if (inserted) {
      nodes.push_back(key);
      s.multiplicity.push_back(0);
    }
    ++s.multiplicity[it->second];
    s.node_of_point[n] = it->second;
  }
  s.nodes.resize(static_cast<Eigen::Index>(nodes.size()), dims);
  for (size_t n = 0; n < nodes.size(); ++n) {
    for (int j = 0; j < dims; ++j) s.nodes(static_cast<Eigen::Index>(n), j) = nodes[n][j];
  }
  double product = 1.0;
  for (const auto& v : s.axis_values) product *= static_cast<double>(v.size());
  const bool equal_multiplicity = std::all_of(s.multiplicity.begin(), s.multiplicity.end(),
                                              [&](int m) { return m == s.multiplicity.front(); });
  // Distinct nodes drawn from the product, as many as the product has: all of them.
  s.complete = product == static_cast<double>(nodes.size()) && equal_multiplicity;
  s.cycles = s.complete ? s.multiplicity.front() : 0;
  return s;
}

}  // namespace orthocal
