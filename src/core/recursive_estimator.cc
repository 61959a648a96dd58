#include "orthocal/core/recursive_estimator.h"

#include <cmath>
#include <string>

#include "orthocal/core/error.h"

namespace orthocal {

RecursiveEstimator::RecursiveEstimator(OrthonormalBasis basis, int outputs, double q,
                                       const Eigen::MatrixXd& prior)
    : basis_(std::move(basis)), outputs_(outputs), q_(q) {
  const int m = basis_.size();
  if (outputs < 1) throw InputError("estimator: at least one output component is needed");
  if (!(std::isfinite(q) && q >= 0.0)) {
    throw InputError("estimator: q must be finite and >= 0, got " + std::to_string(q));
  }
  b_.assign(static_cast<size_t>(m) * outputs, 0.0);
  if (prior.size() != 0) {
    if (prior.rows() != m || prior.cols() != outputs) {
      throw InputError("estimator: the prior is " + std::to_string(prior.rows()) + "x" +
                       std::to_string(prior.cols()) + ", expected " + std::to_string(m) + "x" +
                       std::to_string(outputs) + " (terms x components)");
    }
    if (!prior.allFinite()) throw InputError("estimator: the prior has non-finite coefficients");
    // b(0) = q·ĉ(0)
    for (int i = 0; i < m; ++i) {
      for (int k = 0; k < outputs; ++k) b_[static_cast<size_t>(i) * outputs + k] = q * prior(i, k);
    }
  }
  u_.resize(m);
  scratch_.resize(basis_.scratch_size());
}

Eigen::MatrixXd RecursiveEstimator::Accumulator() const {
  const int m = basis_.size();
  Eigen::MatrixXd b(m, outputs_);
  for (int i = 0; i < m; ++i) {
    for (int k = 0; k < outputs_; ++k) b(i, k) = b_[static_cast<size_t>(i) * outputs_ + k];
  }
  return b;
}

Eigen::MatrixXd RecursiveEstimator::Coefficients() const {
  if (!(q_ + count_ > 0.0)) {
    throw InputError("estimator: no observations and q = 0, so there is nothing to estimate from");
  }
  return Accumulator() / (q_ + count_);  // (14)
}

}  // namespace orthocal
