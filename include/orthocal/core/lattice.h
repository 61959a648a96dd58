#pragma once
// The structure of a calibration point multiset: is it a complete orthogonal lattice (the paper's
// "orthogonal lattice", every node of a Cartesian product of axis values present the same number
// of times r), or an arbitrary multiset?
//
// Coordinates are compared exactly. Lattice points come from a target's geometry and a capture's
// known levels, so equal nodes have bit-identical coordinates.

#include <vector>

#include <Eigen/Core>

namespace orthocal {

struct LatticeStructure {
  // Distinct values along each axis, ascending.
  std::vector<std::vector<double>> axis_values;
  // Distinct points, one per row, in order of first appearance, and how often each appears.
  Eigen::MatrixXd nodes;
  std::vector<int> multiplicity;
  // For each input point, its row in `nodes`.
  std::vector<int> node_of_point;
  // True when every node of the Cartesian product of axis_values appears exactly `cycles` times.
  bool complete = false;
  int cycles = 0;
};

// Points are one per row. Throws InputError for no points or non-finite coordinates.
LatticeStructure AnalyzeLattice(const Eigen::MatrixXd& points);

}  // namespace orthocal
