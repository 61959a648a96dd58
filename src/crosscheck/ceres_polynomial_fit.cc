#include "orthocal/crosscheck/ceres_polynomial_fit.h"

#include <cmath>
#include <memory>
#include <vector>

#include <ceres/ceres.h>

#include "crosscheck/solver_options.h"
#include "orthocal/core/error.h"
#include "orthocal/core/monomials.h"

namespace orthocal {
namespace {

// r = z − e(t)ᵀ a, linear in a: the Jacobian is −e(t)ᵀ.
class MonomialResidual final : public ceres::CostFunction {
 public:
  MonomialResidual(Eigen::VectorXd monomials, double z) : e_(std::move(monomials)), z_(z) {
    set_num_residuals(1);
    mutable_parameter_block_sizes()->push_back(static_cast<int>(e_.size()));
  }
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override {
    Eigen::Map<const Eigen::VectorXd> a(parameters[0], e_.size());
    residuals[0] = z_ - e_.dot(a);
    if (jacobians != nullptr && jacobians[0] != nullptr) {
      Eigen::Map<Eigen::VectorXd>(jacobians[0], e_.size()) = -e_;
    }
    return true;
  }

 private:
  Eigen::VectorXd e_;
  double z_;
};

// r = √q (G a − c0), the prior M(0) = qI on the orthonormal coefficients c = G a.
class PriorResidual final : public ceres::CostFunction {
 public:
  PriorResidual(Eigen::MatrixXd g, Eigen::VectorXd c0) : g_(std::move(g)), c0_(std::move(c0)) {
    set_num_residuals(static_cast<int>(g_.rows()));
    mutable_parameter_block_sizes()->push_back(static_cast<int>(g_.cols()));
  }
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override {
    Eigen::Map<const Eigen::VectorXd> a(parameters[0], g_.cols());
    Eigen::Map<Eigen::VectorXd>(residuals, g_.rows()) = g_ * a - c0_;
    if (jacobians != nullptr && jacobians[0] != nullptr) {
      // Row-major, as Ceres expects.
      Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(
          jacobians[0], g_.rows(), g_.cols()) = g_;
    }
    return true;
  }

 private:
  Eigen::MatrixXd g_;
  Eigen::VectorXd c0_;
};

}  // namespace

std::string RobustLossName(RobustLoss loss) {
  switch (loss) {
    case RobustLoss::kNone:
      return "none";
    case RobustLoss::kHuber:
      return "huber";
    case RobustLoss::kCauchy:
      return "cauchy";
  }
  return "unknown";
}

CeresFitResult FitWithCeres(const OrthonormalBasis& basis, const Eigen::MatrixXd& x,
                            const Eigen::MatrixXd& z, const CeresFitOptions& options) {
  const int m = basis.size();
  const int k = basis.dims();
  const int p = static_cast<int>(z.cols());
  if (x.cols() != k || z.rows() != x.rows() || p < 1) {
    throw InputError("ceres fit: expected n x " + std::to_string(k) +
                     " points and n x p measurements with matching n");
  }
  if (!x.allFinite() || !z.allFinite()) throw InputError("ceres fit: non-finite input");
  if (!(std::isfinite(options.q) && options.q >= 0.0)) {
    throw InputError("ceres fit: q must be finite and >= 0");
  }
  if (options.prior.size() != 0 && (options.prior.rows() != m || options.prior.cols() != p)) {
    throw InputError("ceres fit: the prior must be terms x components");
  }
  if (options.loss != RobustLoss::kNone && !(options.loss_scale > 0.0)) {
    throw InputError("ceres fit: the robust loss scale must be positive");
  }

  // Scaled monomials of every point, computed once and shared by the components.
  const Eigen::MatrixXd monomials = MonomialMatrix(basis.exponents(), basis.scaling(), x);
  // G = Γ^{-T}: c = G a, since a = Γᵀ c.
  Eigen::MatrixXd g;
  if (options.q > 0.0) {
    g = basis.gamma().transpose().triangularView<Eigen::Upper>().solve(
        Eigen::MatrixXd::Identity(m, m));
  }

  CeresFitResult result;
  result.coefficients = Eigen::MatrixXd::Zero(m, p);
  result.converged = true;
  for (int c = 0; c < p; ++c) {
    ceres::Problem::Options problem_options;
    problem_options.cost_function_ownership = ceres::TAKE_OWNERSHIP;
    problem_options.loss_function_ownership = ceres::TAKE_OWNERSHIP;
    ceres::Problem problem(problem_options);
    double* a = result.coefficients.col(c).data();
    for (Eigen::Index n = 0; n < x.rows(); ++n) {
      ceres::LossFunction* loss = nullptr;
      if (options.loss == RobustLoss::kHuber) loss = new ceres::HuberLoss(options.loss_scale);
      if (options.loss == RobustLoss::kCauchy) loss = new ceres::CauchyLoss(options.loss_scale);
      problem.AddResidualBlock(new MonomialResidual(monomials.row(n).transpose(), z(n, c)), loss,
                               a);
    }
    if (options.q > 0.0) {
      const double root_q = std::sqrt(options.q);
      const Eigen::VectorXd c0 =
          options.prior.size() ? Eigen::VectorXd(options.prior.col(c)) : Eigen::VectorXd::Zero(m);
      problem.AddResidualBlock(new PriorResidual(root_q * g, root_q * c0), nullptr, a);
    }
    ceres::Solver::Options solver =
        QuietSolverOptions(ceres::DENSE_QR, options.max_iterations, 1e-16, 1e-16);
    // The problem is linear (or nearly, with a robust loss): start with almost no damping.
    solver.initial_trust_region_radius = 1e16;
    solver.max_trust_region_radius = 1e32;
    ceres::Solver::Summary summary;
    ceres::Solve(solver, &problem, &summary);
    result.iterations += static_cast<int>(summary.iterations.size());
    result.converged = result.converged && summary.IsSolutionUsable();
    result.report = summary.BriefReport();
  }
  return result;
}

}  // namespace orthocal
