#include "orthocal/core/exponent_set.h"

#include <algorithm>
#include <set>
#include <sstream>

#include "orthocal/core/error.h"

namespace orthocal {
namespace {

// Larger sets are certainly a mistake (a 2-D degree-1000 tensor set has a million terms).
constexpr long kMaxTerms = 200000;

void CheckDims(int dims) {
  if (dims < 1) {
    throw InputError("exponent set: the number of axes must be at least 1, got " +
                     std::to_string(dims));
  }
}

void CheckDegrees(const std::vector<int>& max_degrees) {
  CheckDims(static_cast<int>(max_degrees.size()));
  long terms = 1;
  for (size_t j = 0; j < max_degrees.size(); ++j) {
    if (max_degrees[j] < 0) {
      throw InputError("exponent set: degree along axis " + std::to_string(j + 1) +
                       " must be at least 0, got " + std::to_string(max_degrees[j]));
    }
    terms *= max_degrees[j] + 1;
    if (terms > kMaxTerms) {
      throw InputError("exponent set: degrees give more than " + std::to_string(kMaxTerms) +
                       " terms; lower the degrees");
    }
  }
}

// Colexicographic: the last axis is the most significant digit, as in rule (3).
bool ColexLess(const MultiIndex& a, const MultiIndex& b) {
  for (size_t j = a.size(); j-- > 0;) {
    if (a[j] != b[j]) return a[j] < b[j];
  }
  return false;
}

std::string FormatTerm(const MultiIndex& t) {
  std::ostringstream out;
  out << "(";
  for (size_t j = 0; j < t.size(); ++j) out << (j ? "," : "") << t[j];
  out << ")";
  return out.str();
}

}  // namespace

std::string AxisName(const std::vector<std::string>& names, int axis) {
  if (axis >= 0 && axis < static_cast<int>(names.size()) && !names[axis].empty()) {
    return names[axis];
  }
  return "x" + std::to_string(axis + 1);
}

ExponentSet::ExponentSet(int dims, std::vector<int> exponents)
    : dims_(dims), exponents_(std::move(exponents)), max_degrees_(dims, 0) {
  for (int t = 0; t < size(); ++t) {
    for (int j = 0; j < dims_; ++j) max_degrees_[j] = std::max(max_degrees_[j], exponent(t, j));
  }
}

ExponentSet ExponentSet::Tensor(const std::vector<int>& max_degrees) {
  CheckDegrees(max_degrees);
  const int dims = static_cast<int>(max_degrees.size());
  int terms = 1;
  for (int s : max_degrees) terms *= s + 1;
  std::vector<int> exponents;
  exponents.reserve(static_cast<size_t>(terms) * dims);
  for (int i = 0; i < terms; ++i) {
    const MultiIndex m = TensorMultiIndex(i, max_degrees);
    exponents.insert(exponents.end(), m.begin(), m.end());
  }
  return ExponentSet(dims, std::move(exponents));
}

ExponentSet ExponentSet::TotalDegree(int dims, int total_degree) {
  CheckDims(dims);
  return TotalDegree(std::vector<int>(dims, std::max(total_degree, 0)), total_degree);
}

ExponentSet ExponentSet::TotalDegree(const std::vector<int>& max_degrees, int total_degree) {
  if (total_degree < 0) {
    throw InputError("exponent set: total degree must be at least 0, got " +
                     std::to_string(total_degree));
  }
  CheckDegrees(max_degrees);
  const ExponentSet box = Tensor(max_degrees);
  std::vector<int> exponents;
  for (int t = 0; t < box.size(); ++t) {
    int sum = 0;
    for (int j = 0; j < box.dims(); ++j) sum += box.exponent(t, j);
    if (sum <= total_degree) {
      for (int j = 0; j < box.dims(); ++j) exponents.push_back(box.exponent(t, j));
    }
  }
  return ExponentSet(box.dims(), std::move(exponents));
}

ExponentSet ExponentSet::DownwardClosed(int dims, std::vector<MultiIndex> terms) {
  CheckDims(dims);
  if (terms.empty()) throw InputError("exponent set: no terms given; include at least (0,…,0)");
  if (static_cast<long>(terms.size()) > kMaxTerms) {
    throw InputError("exponent set: more than " + std::to_string(kMaxTerms) + " terms");
  }
  for (const MultiIndex& t : terms) {
    if (static_cast<int>(t.size()) != dims) {
      throw InputError("exponent set: term " + FormatTerm(t) + " has " + std::to_string(t.size()) +
                       " exponents, expected " + std::to_string(dims));
    }
    for (int e : t) {
      if (e < 0)
        throw InputError("exponent set: term " + FormatTerm(t) + " has a negative exponent");
    }
  }
  std::sort(terms.begin(), terms.end(), ColexLess);
  for (size_t i = 1; i < terms.size(); ++i) {
    if (terms[i] == terms[i - 1]) {
      throw InputError("exponent set: term " + FormatTerm(terms[i]) + " is listed twice");
    }
  }
  const std::set<MultiIndex> members(terms.begin(), terms.end());
  for (const MultiIndex& t : terms) {
    for (int j = 0; j < dims; ++j) {
      if (t[j] == 0) continue;
      MultiIndex lower = t;
      --lower[j];
      if (!members.count(lower)) {
        throw InputError("exponent set is not downward-closed: " + FormatTerm(t) +
                         " is present but " + FormatTerm(lower) +
                         " is not; add it or remove the higher term");
      }
    }
  }
  std::vector<int> exponents;
  exponents.reserve(terms.size() * dims);
  for (const MultiIndex& t : terms) exponents.insert(exponents.end(), t.begin(), t.end());
  return ExponentSet(dims, std::move(exponents));
}

int ExponentSet::TensorFlatIndex(const MultiIndex& exponents, const std::vector<int>& max_degrees) {
  if (exponents.size() != max_degrees.size()) {
    throw InputError("rule (3): " + std::to_string(exponents.size()) + " exponents for " +
                     std::to_string(max_degrees.size()) + " axes");
  }
  int flat = 0;
  int stride = 1;
  for (size_t j = 0; j < exponents.size(); ++j) {
    if (exponents[j] < 0 || exponents[j] > max_degrees[j]) {
      throw InputError("rule (3): exponent " + std::to_string(exponents[j]) + " along axis " +
                       std::to_string(j + 1) + " is outside 0.." + std::to_string(max_degrees[j]));
    }
    flat += stride * exponents[j];
    stride *= max_degrees[j] + 1;
  }
  return flat;
}

MultiIndex ExponentSet::TensorMultiIndex(int flat_index, const std::vector<int>& max_degrees) {
  int terms = 1;
  for (int s : max_degrees) terms *= s + 1;
  if (flat_index < 0 || flat_index >= terms) {
    throw InputError("rule (3): index " + std::to_string(flat_index) + " is outside 0.." +
                     std::to_string(terms - 1));
  }
  MultiIndex m(max_degrees.size());
  for (size_t j = 0; j < max_degrees.size(); ++j) {
    m[j] = flat_index % (max_degrees[j] + 1);
    flat_index /= max_degrees[j] + 1;
  }
  return m;
}

MultiIndex ExponentSet::term(int t) const {
  return MultiIndex(exponents_.begin() + t * dims_, exponents_.begin() + (t + 1) * dims_);
}

int ExponentSet::total_degree() const {
  int best = 0;
  for (int t = 0; t < size(); ++t) {
    int sum = 0;
    for (int j = 0; j < dims_; ++j) sum += exponent(t, j);
    best = std::max(best, sum);
  }
  return best;
}

bool ExponentSet::is_tensor() const {
  int terms = 1;
  for (int s : max_degrees_) terms *= s + 1;
  return terms == size();  // downward closed and of full size means the whole box
}

std::optional<int> ExponentSet::Find(const MultiIndex& e) const {
  if (static_cast<int>(e.size()) != dims_) return std::nullopt;
  // Terms are sorted colexicographically, so a binary search finds any term.
  int lo = 0;
  int hi = size();
  while (lo < hi) {
    const int mid = (lo + hi) / 2;
    const MultiIndex m = term(mid);
    if (ColexLess(m, e)) {
      lo = mid + 1;
    } else {
      hi = mid;
    }
  }
  if (lo < size() && term(lo) == e) return lo;
  return std::nullopt;
}

std::string ExponentSet::TermName(int t, const std::vector<std::string>& axis_names) const {
  std::string name;
  for (int j = 0; j < dims_; ++j) {
    const int e = exponent(t, j);
    if (e == 0) continue;
    if (!name.empty()) name += "*";
    name += AxisName(axis_names, j);
    if (e > 1) name += "^" + std::to_string(e);
  }
  return name.empty() ? "1" : name;
}

ExponentSet ExponentSet::TensorWithPlaneTotal(const std::vector<int>& max_degrees,
                                              int board_total) {
  if (board_total < 0) return Tensor(max_degrees);
  const ExponentSet tensor = Tensor(max_degrees);
  std::vector<MultiIndex> terms;
  for (int i = 0; i < tensor.size(); ++i) {
    MultiIndex e = tensor.term(i);
    if (e[0] + e[1] <= board_total) terms.push_back(std::move(e));
  }
  return DownwardClosed(static_cast<int>(max_degrees.size()), terms);
}

}  // namespace orthocal
