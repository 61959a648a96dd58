#include "orthocal/core/orthonormal_polynomials_1d.h"

#include <algorithm>
#include <cmath>

#include "orthocal/core/error.h"

namespace orthocal {
namespace {

// The number of distinct values, counted up to `enough` (what a degree needs is known).
int CountDistinct(const std::vector<double>& v, int enough) {
  std::vector<double> seen;
  for (double x : v) {
    if (std::find(seen.begin(), seen.end(), x) == seen.end()) {
      seen.push_back(x);
      if (static_cast<int>(seen.size()) >= enough) break;
    }
  }
  return static_cast<int>(seen.size());
}

}  // namespace

OrthonormalPolynomials1D OrthonormalPolynomials1D::OnPoints(const std::vector<double>& points,
                                                            int degree,
                                                            const std::vector<double>& weights,
                                                            const std::string& axis_name) {
  if (degree < 0) {
    throw InputError("degree along axis " + axis_name + " must be at least 0, got " +
                     std::to_string(degree));
  }
  const size_t n = points.size();
  if (!weights.empty() && weights.size() != n) {
    throw InputError("axis " + axis_name + ": " + std::to_string(weights.size()) + " weights for " +
                     std::to_string(n) + " points");
  }
  for (size_t i = 0; i < n; ++i) {
    if (!std::isfinite(points[i])) {
      throw InputError("axis " + axis_name + ": point " + std::to_string(i) + " is not finite");
    }
    if (!weights.empty() && !(std::isfinite(weights[i]) && weights[i] > 0.0)) {
      throw InputError("axis " + axis_name + ": weight " + std::to_string(i) +
                       " must be finite and positive");
    }
  }
  const int distinct = CountDistinct(points, degree + 1);
  if (degree >= distinct) {
    throw InputError("degree " + std::to_string(degree) + " along axis " + axis_name +
                     " needs at least " + std::to_string(degree + 1) +
                     " distinct values, the lattice has " + std::to_string(distinct) +
                     "; lower the degree or add values along that axis");
  }

  Eigen::Map<const Eigen::VectorXd> t(points.data(), static_cast<Eigen::Index>(n));
  Eigen::VectorXd w =
      weights.empty()
          ? Eigen::VectorXd::Constant(static_cast<Eigen::Index>(n), 1.0)
          : Eigen::Map<const Eigen::VectorXd>(weights.data(), static_cast<Eigen::Index>(n)).eval();
  w /= w.sum();

  OrthonormalPolynomials1D p;
  p.a_.assign(degree + 1, 0.0);
  p.b_.assign(degree + 1, 0.0);
  p.c_.assign(degree + 1, 1.0);
  p.epsilon_ = Eigen::MatrixXd::Zero(degree + 1, degree + 1);
  p.epsilon_(0, 0) = 1.0;  // Σ w = 1, so v_0 = 1 is normalised

  Eigen::VectorXd prev = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(n));
  Eigen::VectorXd cur = Eigen::VectorXd::Ones(static_cast<Eigen::Index>(n));
  for (int k = 0; k < degree; ++k) {
    // Project t·v_k onto v_k and v_{k−1}, twice: the second pass removes what rounding left.
    Eigen::VectorXd next = t.cwiseProduct(cur);
    double a = 0.0;
    double b = 0.0;
    for (int pass = 0; pass < 2; ++pass) {
      const double da = w.dot(next.cwiseProduct(cur));
      const double db = k > 0 ? w.dot(next.cwiseProduct(prev)) : 0.0;
      next -= da * cur + db * prev;
      a += da;
      b += db;
    }
    const double c = std::sqrt(w.dot(next.cwiseProduct(next)));
    next /= c;
    p.a_[k] = a;
    p.b_[k] = b;
    p.c_[k + 1] = c;
    // The same recurrence on the monomial coefficients.
    Eigen::VectorXd e = Eigen::VectorXd::Zero(degree + 1);
    e.tail(degree) = p.epsilon_.row(k).head(degree).transpose();
    e -= a * p.epsilon_.row(k).transpose();
    if (k > 0) e -= b * p.epsilon_.row(k - 1).transpose();
    p.epsilon_.row(k + 1) = e.transpose() / c;
    prev.swap(cur);
    cur.swap(next);
  }
  return p;
}

void OrthonormalPolynomials1D::Evaluate(double t, double* values) const {
  const int s = degree();
  values[0] = 1.0;
  if (s == 0) return;
  values[1] = (t - a_[0]) / c_[1];
  for (int k = 1; k < s; ++k) {
    values[k + 1] = ((t - a_[k]) * values[k] - b_[k] * values[k - 1]) / c_[k + 1];
  }
}

Eigen::VectorXd OrthonormalPolynomials1D::Evaluate(double t) const {
  Eigen::VectorXd v(degree() + 1);
  Evaluate(t, v.data());
  return v;
}

}  // namespace orthocal
