#pragma once
// The recursive estimator of (13)/(14), in streaming form.
//
// The optimal filter (10)–(12) needs the weight matrix M(n) = qI + Σ H(n)ᵀH(n) inverted at
// every step. Accumulating b instead,
//
//   b(0) = q·ĉ(0),   b(n) = b(n−1) + u(x(n))·z(n)ᵀ,   (13)
//
// and forming the estimate at the end of each full cycle r of the N points,
//
//   ĉ(rN) = b(rN) / (q + rN),   (14)
//
// needs no inverse at all, because on a basis orthonormal on the points M(rN) = (q + rN)·I.
// Several output components are estimated at once: b and ĉ have one column per component.
//
// (14) is exact only when the points added are whole cycles of the multiset the basis is
// orthonormal on. PolynomialFit guarantees that by building the basis on the observed points; a
// caller using this class directly must do the same (a missing corner means a new basis).
//
//   RecursiveEstimator est(basis, 3, /*q=*/1.0);
//   for (n...) est.Add(x[n], z[n]);
//   Eigen::MatrixXd c = est.Coefficients();   // size() × 3

#include <vector>

#include <Eigen/Core>

#include "orthocal/core/orthonormal_basis.h"

namespace orthocal {

class RecursiveEstimator {
 public:
  // prior: ĉ(0), basis.size() × outputs; empty means zero. Throws InputError for q < 0, a prior
  // of the wrong size or with non-finite entries.
  RecursiveEstimator(OrthonormalBasis basis, int outputs, double q = 0.0,
                     const Eigen::MatrixXd& prior = Eigen::MatrixXd());

  // (13) for one observation z (outputs() values) at x (basis.dims() values, original units).
  void Add(const double* x, const double* z) {
    basis_.Evaluate(x, u_.data(), scratch_.data());
    const int m = static_cast<int>(u_.size());
    double* b = b_.data();
    for (int i = 0; i < m; ++i) {
      const double ui = u_[i];
      for (int k = 0; k < outputs_; ++k) b[k] += ui * z[k];
      b += outputs_;
    }
    count_ += 1.0;
  }

  int outputs() const { return outputs_; }
  double q() const { return q_; }
  // n: the number of observations added.
  double count() const { return count_; }
  const OrthonormalBasis& basis() const { return basis_; }

  // (14): ĉ = b / (q + n), size() × outputs. Throws InputError when q + n = 0 (nothing to
  // estimate from).
  Eigen::MatrixXd Coefficients() const;
  // b, size() × outputs.
  Eigen::MatrixXd Accumulator() const;

 private:
  OrthonormalBasis basis_;
  int outputs_ = 0;
  double q_ = 0.0;
  double count_ = 0.0;
  std::vector<double> b_;  // term-major: b_[i * outputs_ + k]
  std::vector<double> u_;
  std::vector<double> scratch_;
};

}  // namespace orthocal
