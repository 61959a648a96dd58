#pragma once
// The Ceres solver options every orthocal problem starts from (the pose solves, the joint
// refinement, the polynomial cross-check, the exports' classical fits): one thread, so that the
// results are byte-identical from run to run (no sums in thread order), no log, and the problem's
// own linear solver, iteration cap and tolerances. Private to src/: it includes Ceres.

#include <ceres/solver.h>

namespace orthocal {

inline ceres::Solver::Options QuietSolverOptions(ceres::LinearSolverType linear_solver,
                                                 int max_iterations, double cost_tolerance,
                                                 double parameter_tolerance) {
  ceres::Solver::Options options;
  options.linear_solver_type = linear_solver;
  options.max_num_iterations = max_iterations;
  options.function_tolerance = cost_tolerance;
  options.gradient_tolerance = cost_tolerance;
  options.parameter_tolerance = parameter_tolerance;
  options.num_threads = 1;
  options.logging_type = ceres::SILENT;
  return options;
}

}  // namespace orthocal
