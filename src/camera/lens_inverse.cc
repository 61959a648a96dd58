#include "lens_inverse.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <optional>
#include <set>
#include <utility>
#include <vector>

#include "orthocal/core/error.h"
#include "orthocal/core/parallel_for.h"

namespace orthocal::camera {

ScatteredFit FitInverse(const LensFit& forward, int max_degree, int* degree_out) {
  const Eigen::Index n = forward.x.rows();
  // Each view's u hull, at each of its levels.
  std::map<int, std::vector<Eigen::Vector2d>> u_of_view;
  std::map<int, std::set<double>> levels_of_view;
  for (Eigen::Index i = 0; i < n; ++i) {
    const int v = forward.rows[static_cast<size_t>(i)].first;
    u_of_view[v].emplace_back(forward.x(i, 0), forward.x(i, 1));
    levels_of_view[v].insert(forward.x(i, 2));
  }
  std::vector<std::vector<Eigen::Vector2d>> hulls;
  std::vector<const std::set<double>*> hull_levels;
  for (const auto& [v, points] : u_of_view) {
    hulls.push_back(model::ConvexHull(points));
    hull_levels.push_back(&levels_of_view.at(v));
  }
  std::vector<model::CoverageIndex> per_hull;
  for (const auto& h : hulls) per_hull.emplace_back(std::vector<std::vector<Eigen::Vector2d>>{h});
  const AxisScaling& s = forward.fit.map.scaling();
  const Eigen::Vector2d lo = (s.center() - s.half_range()).head<2>(),
                        hi = (s.center() + s.half_range()).head<2>();
  const double step = std::max(hi.x() - lo.x(), hi.y() - lo.y()) / 60.0;
  std::vector<Eigen::Vector3d> fit_u, check_u;
  for (Eigen::Index i = 0; i < n; ++i)
    fit_u.emplace_back(forward.x(i, 0), forward.x(i, 1), forward.x(i, 2));
  for (int grid = 0; grid < 2; ++grid) {
    const double offset = grid == 0 ? 0.0 : 0.5 * step;
    for (double a = lo.x() + offset; a <= hi.x(); a += step) {
      for (double b = lo.y() + offset; b <= hi.y(); b += step) {
        std::set<double> levels;
        for (size_t h = 0; h < hulls.size(); ++h) {
          if (per_hull[h].Inside(Eigen::Vector2d(a, b)))
            levels.insert(hull_levels[h]->begin(), hull_levels[h]->end());
        }
        for (double level : levels) (grid == 0 ? fit_u : check_u).emplace_back(a, b, level);
      }
    }
  }
  auto forward_estimates = [&](const std::vector<Eigen::Vector3d>& u, Eigen::MatrixXd* y,
                               Eigen::MatrixXd* target) {
    y->resize(static_cast<Eigen::Index>(u.size()), 3);
    target->resize(static_cast<Eigen::Index>(u.size()), 2);
    for (size_t i = 0; i < u.size(); ++i) {
      const Eigen::VectorXd p = forward.fit.map.Evaluate(u[i]);
      y->row(static_cast<Eigen::Index>(i)) << p[0], p[1], u[i].z();
      target->row(static_cast<Eigen::Index>(i)) << u[i].x(), u[i].y();
    }
  };
  Eigen::MatrixXd y, target, y_check, target_check;
  forward_estimates(fit_u, &y, &target);
  forward_estimates(check_u, &y_check, &target_check);
  ScatteredFitOptions options;
  options.input_names = {"pixel_x", "pixel_y", "level"};
  options.output_names = {"u1", "u2"};
  // A degree's fit and its round trip on the check points; `failed` when the points cannot
  // support it.
  struct Trial {
    ScatteredFit q;
    bool failed = false;
    double rms = 0, worst = 0;
  };
  auto attempt = [&](int d) {
    Trial t;
    try {
      t.q = FitScattered(LensExponents(d, forward.shape.level_degree), y, target,
                         AxisScaling::FromPoints(y), options);
    } catch (const NumericalFailure&) {
      t.failed = true;
      return t;
    }
    Eigen::MatrixXd u_back(y_check.rows(), 3);
    u_back.leftCols(2) = t.q.map.EvaluateRows(y_check);
    u_back.col(2) = y_check.col(2);
    const Eigen::MatrixXd p = forward.fit.map.EvaluateRows(u_back);
    const Eigen::VectorXd error = (p - y_check.leftCols(2)).rowwise().norm();
    t.worst = error.size() ? error.maxCoeff() : 0.0;
    t.rms = error.size() ? std::sqrt(error.squaredNorm() / static_cast<double>(error.size())) : 0.0;
    return t;
  };
  // Up from the forward's degree until three in a row bring nothing or the round trip is within
  // 0.01 px everywhere; two degrees at a time, one on each core, taken in order.
  std::optional<ScatteredFit> best;
  double best_rms = std::numeric_limits<double>::infinity();
  int since_best = 0;
  bool done = false;
  for (int d = std::max(3, forward.shape.radial - 2); !done && d <= max_degree && since_best < 3;) {
    std::vector<int> batch;
    for (int e = d; e <= std::min(max_degree, d + 1); ++e) {
      if (LensTerms(e, forward.shape.level_degree) * 4 > y.rows()) break;
      batch.push_back(e);
    }
    if (batch.empty()) break;
    std::vector<Trial> trials(batch.size());
    ParallelFor(static_cast<int>(batch.size()), [&](int i) {
      trials[static_cast<size_t>(i)] = attempt(batch[static_cast<size_t>(i)]);
    });
    for (size_t i = 0; i < batch.size() && !done; ++i) {
      Trial& t = trials[i];
      if (i > 0 && since_best >= 3) break;
      if (t.failed) {
        done = true;  // too few points for this degree: the lower ones are all there is
        break;
      }
      if (t.rms < best_rms) {
        best_rms = t.rms;
        best = std::move(t.q);
        *degree_out = batch[i];
        since_best = 0;
      } else {
        ++since_best;
      }
      done = t.worst < 0.01;
    }
    d += static_cast<int>(batch.size());
  }
  if (!best) throw InputError("too few corners to fit the inverse of the lens; add views");
  return std::move(*best);
}

}  // namespace orthocal::camera
