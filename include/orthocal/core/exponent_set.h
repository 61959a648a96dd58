#pragma once
// Exponent sets: which monomials e_i(x) = x1^i1 · x2^i2 · … · xk^ik a polynomial uses, (2).
//
// Every set orthocal builds is downward closed: if x1^2·x3 is in the set, so are x1·x3, x1^2,
// x3, x1 and 1. Terms are stored in colexicographic order (the last axis is the most
// significant digit). For the paper's tensor sets this is exactly index rule (3):
//
//   i = i1 + (s1+1)·i2 + (s1+1)(s2+1)·i3 + …
//
// and for any downward-closed set it is an order in which every term comes after all the terms
// that divide it, so that an orthonormal basis built in this order is triangular:
// u_i' = Σ_{i ≤ i'} γ_i'i e_i.
//
// Example:
//   ExponentSet s = ExponentSet::Tensor({2, 2, 1});   // the paper's (19): 18 terms
//   s.exponent(16, 0) == 1; s.exponent(16, 1) == 2; s.exponent(16, 2) == 1;  // x1·x2²·x3

#include <optional>
#include <string>
#include <vector>

namespace orthocal {

using MultiIndex = std::vector<int>;

class ExponentSet {
 public:
  // All (i1..ik) with 0 ≤ i_j ≤ s_j, in the order of rule (3). Throws InputError for k < 1 or a
  // negative degree.
  static ExponentSet Tensor(const std::vector<int>& max_degrees);

  // All (i1..ik) with i1 + … + ik ≤ total_degree and, when max_degrees is given, i_j ≤ s_j.
  static ExponentSet TotalDegree(int dims, int total_degree);
  static ExponentSet TotalDegree(const std::vector<int>& max_degrees, int total_degree);

  // Any downward-closed set. Throws InputError, naming the offending term, when a term is
  // duplicated, has the wrong length or a negative exponent, or when a divisor of a term is
  // missing.
  static ExponentSet DownwardClosed(int dims, std::vector<MultiIndex> terms);

  // The tensor set of max_degrees, and with board_total ≥ 0 only its terms whose first two
  // exponents sum to at most board_total (a total degree over the board or image axes, a tensor
  // degree along the others): the sets of the plane's and the camera's components.
  static ExponentSet TensorWithPlaneTotal(const std::vector<int>& max_degrees, int board_total);

  // Rule (3) for the tensor set with maximum degrees s, and its inverse.
  static int TensorFlatIndex(const MultiIndex& exponents, const std::vector<int>& max_degrees);
  static MultiIndex TensorMultiIndex(int flat_index, const std::vector<int>& max_degrees);

  int dims() const { return dims_; }
  int size() const { return static_cast<int>(exponents_.size()) / dims_; }
  int exponent(int term, int axis) const { return exponents_[term * dims_ + axis]; }
  MultiIndex term(int term) const;
  // The largest exponent along each axis.
  const std::vector<int>& max_degrees() const { return max_degrees_; }
  int total_degree() const;
  // True when the set is the full tensor set of its max_degrees().
  bool is_tensor() const;
  // The position of a term, or nullopt when it is not in the set.
  std::optional<int> Find(const MultiIndex& exponents) const;
  // A readable name such as "x1^2*x3" (or "1"), with the given axis names (default x1, x2, …).
  std::string TermName(int term, const std::vector<std::string>& axis_names = {}) const;

  bool operator==(const ExponentSet& other) const {
    return dims_ == other.dims_ && exponents_ == other.exponents_;
  }

 private:
  ExponentSet(int dims, std::vector<int> exponents);
  int dims_ = 0;
  std::vector<int> exponents_;  // size() × dims(), row per term
  std::vector<int> max_degrees_;
};

// The name of axis `axis` in `names`, or "x<axis+1>" when names is too short.
std::string AxisName(const std::vector<std::string>& names, int axis);

}  // namespace orthocal
