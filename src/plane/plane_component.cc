#include "plane_component.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <set>
#include <utility>

#include <Eigen/Dense>

#include "orthocal/core/error.h"
#include "orthocal/core/exponent_set.h"
#include "orthocal/core/model_selection.h"
#include "orthocal/core/robust_statistics.h"

namespace orthocal::plane {
namespace {

Eigen::MatrixXd InputMatrix(const Observations& o, const std::vector<int>& rows, int dims) {
  Eigen::MatrixXd x(static_cast<Eigen::Index>(rows.size()), dims);
  for (size_t r = 0; r < rows.size(); ++r) {
    for (int j = 0; j < dims; ++j) x(static_cast<Eigen::Index>(r), j) = o.x[rows[r]][j];
  }
  return x;
}

// Leave-one-group-out residuals in closed form: for the rows G of a group, (I − H_GG)⁻¹ e_G with
// H = U Uᵀ / (q + n) in the fit's orthonormal basis. Infinite where I − H_GG is singular.
// `variance`, if given, receives diag (I − H_GG)⁻¹: each residual's variance in units of σ²
// (large where leaving the group out means extrapolating to it).
Eigen::VectorXd GroupLoo(const PolynomialFit& fit, const Eigen::MatrixXd& x,
                         const std::vector<int>& groups, Eigen::VectorXd* variance = nullptr) {
  const Eigen::MatrixXd u = fit.basis().EvaluateRows(x);
  const double denominator = fit.q() + static_cast<double>(x.rows());
  const Eigen::VectorXd e = fit.residuals().col(0);
  std::map<int, std::vector<int>> members;
  for (size_t i = 0; i < groups.size(); ++i) members[groups[i]].push_back(static_cast<int>(i));
  Eigen::VectorXd loo(e.size());
  if (variance) variance->resize(e.size());
  for (const auto& [g, rows] : members) {
    const int k = static_cast<int>(rows.size());
    Eigen::MatrixXd a = Eigen::MatrixXd::Identity(k, k);
    Eigen::VectorXd eg(k);
    for (int i = 0; i < k; ++i) {
      eg[i] = e[rows[i]];
      for (int j = 0; j < k; ++j) a(i, j) -= u.row(rows[i]).dot(u.row(rows[j])) / denominator;
    }
    const Eigen::FullPivLU<Eigen::MatrixXd> lu(a);
    Eigen::VectorXd r;
    if (lu.rank() < k || lu.rcond() < 1e-10) {
      r = Eigen::VectorXd::Constant(k, std::numeric_limits<double>::infinity());
    } else {
      r = lu.solve(eg);
    }
    for (int i = 0; i < k; ++i) loo[rows[i]] = r[i];
    if (variance) {
      const Eigen::MatrixXd inv =
          lu.rank() < k ? Eigen::MatrixXd::Constant(k, k, std::numeric_limits<double>::infinity())
                        : Eigen::MatrixXd(lu.inverse());
      for (int i = 0; i < k; ++i) (*variance)[rows[i]] = inv(i, i);
    }
  }
  return loo;
}

// The outlier test's σ: MAD σ of the studentised residuals.
double RobustSigma(const Eigen::VectorXd& z) {
  return MadSigma(std::vector<double>(z.data(), z.data() + z.size()));
}

double Rms(const Eigen::VectorXd& v) {
  return v.size() ? std::sqrt(v.squaredNorm() / v.size()) : 0.0;
}

struct Trial {
  std::optional<PolynomialFit> fit;
  Eigen::VectorXd loo;         // leave-one-tag-out
  Eigen::VectorXd corner_loo;  // leave-one-corner-out
  Eigen::VectorXd corner_z;    // the same over its standard deviation in units of σ
  double loo_rms = std::numeric_limits<double>::infinity();
  std::string error;
};

Trial FitWith(const std::vector<int>& degrees, int board_total, const Observations& o,
              const std::vector<int>& rows, int dims, const std::vector<std::string>& input_names,
              const std::string& name, double q) {
  Trial t;
  const Eigen::MatrixXd x = InputMatrix(o, rows, dims);
  Eigen::MatrixXd z(static_cast<Eigen::Index>(rows.size()), 1);
  std::vector<int> groups(rows.size());
  for (size_t r = 0; r < rows.size(); ++r) {
    z(static_cast<Eigen::Index>(r), 0) = o.z[rows[r]];
    groups[r] = o.group[rows[r]];
  }
  FitOptions options;
  options.q = q;
  options.input_names = input_names;
  options.output_names = {name};
  try {
    t.fit =
        PolynomialFit::Fit(ExponentSet::TensorWithPlaneTotal(degrees, board_total), x, z, options);
  } catch (const Error& e) {
    // the lattice cannot support these degrees (NumericalFailure), or not as given (InputError):
    // the trial records why, and the caller judges
    t.error = e.what();
    return t;
  }
  t.loo = GroupLoo(*t.fit, x, groups);
  t.loo_rms = Rms(t.loo);
  // Per corner (all its observations): what the outlier test uses. Leaving out a whole tag
  // extrapolates to the board's own corners, which would look like outliers there.
  std::vector<int> corners(rows.size());
  for (size_t r = 0; r < rows.size(); ++r) {
    const int i = rows[r];
    corners[r] = o.tag[i] >= 0 ? o.tag[i] * 4 + o.corner[i] : -1 - o.group[i];
  }
  Eigen::VectorXd variance;
  t.corner_loo = GroupLoo(*t.fit, x, corners, &variance);
  // Studentised: the residual over its own spread, so that a corner the others extrapolate to
  // is judged by what extrapolation allows.
  t.corner_z = t.corner_loo.array() / variance.array().sqrt();
  return t;
}

// Terms over the first two axes alone.
int BoardTerms(const std::vector<int>& d, int board_total) {
  return board_total < 0 ? (d[0] + 1) * (d[1] + 1) : (board_total + 1) * (board_total + 2) / 2;
}

// The size of ExponentSet::TensorWithPlaneTotal(d, board_total), counted rather than built.
int Terms(const std::vector<int>& d, int board_total = -1) {
  int m = BoardTerms(d, board_total);
  for (size_t i = 2; i < d.size(); ++i) m *= d[i] + 1;
  return m;
}

// Enough points for a degree set: at most half as many terms as distinct nodes, and as board (or
// pixel) points for the terms over the first two axes, so that leaving a tag out stays
// meaningful.
struct Support {
  int nodes = 0, board_points = 0;
  explicit Support(const Observations& o) {
    std::set<std::pair<double, double>> board;
    std::set<std::array<double, 3>> distinct;
    for (const auto& x : o.x) {
      board.insert({x[0], x[1]});
      distinct.insert(x);
    }
    nodes = static_cast<int>(distinct.size());
    board_points = static_cast<int>(board.size());
  }
  bool operator()(const std::vector<int>& d, int total) const {
    return Terms(d, total) <= std::max<int>(1, nodes / 2) &&
           BoardTerms(d, total) <= std::max<int>(1, board_points / 2);
  }
};

// The degree search on the rows `use`: coordinate search over tensor sets from the diagonal,
// then (where asked) total-degree sets over the board axes, keeping every trial in *trials
// (sorted by terms); the choice is the fewest terms within kPlaneDegreeTolerance of the best
// leave-one-tag-out error (model_selection.h).
void SearchDegrees(const ComponentSpec& spec, const Observations& o, const std::vector<int>& use,
                   double q, std::vector<DegreeTrial>* trials, std::vector<int>* degrees,
                   int* board_total) {
  const Support supported(o);
  trials->clear();
  using Key = std::pair<std::vector<int>, int>;
  std::map<Key, double> tried;
  auto evaluate = [&](const std::vector<int>& d, int total) {
    const auto key = std::make_pair(d, total);
    const auto it = tried.find(key);
    if (it != tried.end()) return it->second;
    double loo = std::numeric_limits<double>::infinity();
    if (supported(d, total)) {
      loo = FitWith(d, total, o, use, spec.dims, spec.input_names, spec.name, q).loo_rms;
    }
    tried[key] = loo;
    if (std::isfinite(loo)) trials->push_back({d, Terms(d, total), loo, total});
    return loo;
  };
  std::vector<int> best = spec.min_degree;
  int best_total = -1;
  double best_loo = evaluate(best, -1);
  const int diagonal = std::min(spec.max_degree[0], spec.max_degree[1]);
  for (int s = std::max(spec.min_degree[0], 1); s <= diagonal; ++s) {
    std::vector<int> d = spec.min_degree;
    d[0] = d[1] = s;
    const double loo = evaluate(d, -1);
    if (loo < best_loo) best_loo = loo, best = d;
  }
  for (int round = 0; round < 3; ++round) {
    const std::vector<int> start = best;
    for (int axis = 0; axis < spec.dims; ++axis) {
      for (int s = spec.min_degree[axis]; s <= spec.max_degree[axis]; ++s) {
        std::vector<int> d = best;
        d[axis] = s;
        const double loo = evaluate(d, -1);
        if (loo < best_loo) best_loo = loo, best = d;
      }
    }
    if (best == start) break;
  }
  if (spec.try_board_total && spec.dims == 3) {
    // x^i y^j l^k with i + j ≤ t and k ≤ the level degree: no x^t·y^t corner terms, which a
    // lens does not need and which extrapolate worst.
    const int level_degree = best[2];
    for (int t = std::max(spec.min_degree[0], 2); t <= diagonal; ++t) {
      for (int l = std::max(0, level_degree - 1);
           l <= std::min(spec.max_degree[2], level_degree + 1); ++l) {
        const std::vector<int> d = {t, t, l};
        const double loo = evaluate(d, t);
        if (loo < best_loo) best_loo = loo, best = d, best_total = t;
      }
    }
  }
  if (!std::isfinite(best_loo)) {
    const int groups = static_cast<int>(std::set<int>(o.group.begin(), o.group.end()).size());
    throw InputError(spec.name + ": too few points to fit even the lowest degrees (" +
                     std::to_string(o.size()) + " observations on " + std::to_string(groups) +
                     " tags)");
  }
  const Key choice =
      FewestTermsWithin(tried, Key(best, best_total), best_loo, kPlaneDegreeTolerance,
                        [](const Key& k) { return Terms(k.first, k.second); });
  *degrees = choice.first;
  *board_total = choice.second;
  std::sort(trials->begin(), trials->end(), [](const DegreeTrial& a, const DegreeTrial& b) {
    return a.terms < b.terms || (a.terms == b.terms && std::tie(a.degrees, a.board_total) <
                                                           std::tie(b.degrees, b.board_total));
  });
}

// A component's fit at fixed degrees, with its outliers.
struct OutlierFit {
  std::vector<int> rows;        // those in the fit
  Trial t;                      // the fit on them
  std::vector<Outlier> found;   // excluded
  std::vector<int> found_rows;  // their rows, in step
};

// What the fit at fixed degrees needs to know.
struct FitContext {
  const ComponentSpec& spec;
  const Observations& o;
  const CalibrationOptions& options;
  const detect::ManifestDetection& detections;
  std::vector<int> degrees;
  int board_total = -1;
  Trial Fit(const std::vector<int>& rows) const {
    return FitWith(degrees, board_total, o, rows, spec.dims, spec.input_names, spec.name,
                   options.q);
  }
};

// Outlier rounds: far beyond the robust spread of the studentised leave-one-corner-out
// residuals, three rounds at most; a round whose refit fails (the degrees need the excluded
// points) is taken back.
void ExcludeOutliers(const FitContext& c, OutlierFit* f) {
  if (!(c.options.outlier_sigma > 0)) return;
  auto mark = [&](OutlierFit* s) {
    const double sigma = RobustSigma(s->t.corner_z);
    if (!(sigma > 0)) return 0;
    std::vector<int> keep;
    int found = 0;
    for (size_t r = 0; r < s->rows.size(); ++r) {
      const double e = s->t.corner_loo[static_cast<Eigen::Index>(r)];
      const double z = s->t.corner_z[static_cast<Eigen::Index>(r)];
      if (std::abs(z) > c.options.outlier_sigma * sigma) {
        const int i = s->rows[r];
        Outlier x;
        x.component = c.spec.name;
        x.image = c.o.capture[i] >= 0 ? c.detections.captures[c.o.capture[i]].image : "";
        x.tag_id = c.o.tag[i];
        x.corner = c.o.corner[i];
        x.board_x = c.o.x[i][0], x.board_y = c.o.x[i][1], x.level = c.o.x[i][2];
        x.loo_residual = e;
        // The robust spread of this residual: σ_robust × its own standard-deviation factor.
        x.sigma = sigma * e / z;
        s->found.push_back(x);
        s->found_rows.push_back(i);
        ++found;
      } else {
        keep.push_back(s->rows[r]);
      }
    }
    s->rows = std::move(keep);
    return found;
  };
  auto keep = [](int, const OutlierFit&) { return true; };
  auto refit = [&](OutlierFit* s, int) {
    Trial again = c.Fit(s->rows);
    if (!again.fit) return false;
    s->t = std::move(again);
    return true;
  };
  RunOutlierRounds(f, 3, mark, keep, refit);
}

// A gross outlier bends the fit around it, so that its neighbours, left out, look like outliers
// too. Without it, they fit: an excluded observation whose prediction residual from the final
// fit is within the threshold (over its own spread, 1 + its leverage) is taken back, and the fit
// made again (twice at most).
void TakeBackNeighbours(const FitContext& c, const std::vector<int>& all_rows, OutlierFit* f) {
  for (int pass = 0; pass < 2 && !f->found.empty(); ++pass) {
    const double sigma = RobustSigma(f->t.corner_z);
    std::vector<int> out_rows;
    std::set<int> in(f->rows.begin(), f->rows.end());
    for (int r : all_rows) {
      if (!in.count(r)) out_rows.push_back(r);
    }
    const Eigen::MatrixXd x = InputMatrix(c.o, out_rows, c.spec.dims);
    const Eigen::MatrixXd predicted = f->t.fit->Predict(x);
    const Eigen::MatrixXd u = f->t.fit->basis().EvaluateRows(x);
    const double denominator = f->t.fit->q() + static_cast<double>(f->rows.size());
    std::vector<int> back;
    for (size_t k = 0; k < out_rows.size(); ++k) {
      const double e = c.o.z[out_rows[k]] - predicted(static_cast<Eigen::Index>(k), 0);
      const double spread =
          std::sqrt(1.0 + u.row(static_cast<Eigen::Index>(k)).squaredNorm() / denominator);
      if (std::abs(e) / spread <= c.options.outlier_sigma * sigma) back.push_back(out_rows[k]);
    }
    if (back.empty()) break;
    std::vector<int> keep = f->rows;
    keep.insert(keep.end(), back.begin(), back.end());
    std::sort(keep.begin(), keep.end());
    Trial again = c.Fit(keep);
    if (!again.fit) break;
    const std::set<int> taken(back.begin(), back.end());
    std::vector<Outlier> still;
    for (size_t k = 0; k < f->found.size(); ++k) {
      if (!taken.count(f->found_rows[k])) still.push_back(f->found[k]);
    }
    std::vector<int> still_rows;
    for (int r : f->found_rows) {
      if (!taken.count(r)) still_rows.push_back(r);
    }
    f->found = std::move(still);
    f->found_rows = std::move(still_rows);
    f->rows = keep;
    f->t = std::move(again);
  }
}

// The fit with these degrees on every row, then the outlier rounds and the taking back.
OutlierFit FitExcludingOutliers(const FitContext& c, const std::vector<int>& all_rows,
                                bool explicit_degrees) {
  OutlierFit f;
  f.rows = all_rows;
  f.t = c.Fit(f.rows);
  if (!f.t.fit) {
    throw InputError(std::string(explicit_degrees ? "degrees " : "") +
                     DegreesLabel(c.degrees, c.board_total) + " for " + c.spec.name +
                     ": the lattice cannot support it (" + f.t.error + ")");
  }
  ExcludeOutliers(c, &f);
  TakeBackNeighbours(c, all_rows, &f);
  return f;
}

}  // namespace

FittedComponent FitComponent(const ComponentSpec& spec, const Observations& o,
                             const CalibrationOptions& options,
                             const std::optional<std::vector<int>>& explicit_degrees,
                             const detect::ManifestDetection& detections,
                             std::vector<Outlier>* outliers) {
  std::vector<int> all_rows(o.size());
  for (int i = 0; i < o.size(); ++i) all_rows[i] = i;
  FittedComponent out;
  out.name = spec.name;
  out.unit = spec.unit;
  if (explicit_degrees && static_cast<int>(explicit_degrees->size()) != spec.dims) {
    throw InputError(spec.name + ": " + std::to_string(explicit_degrees->size()) +
                     " degrees given for " + std::to_string(spec.dims) + " inputs; give S1,S2,S3");
  }
  FitContext c{spec, o, options, detections, {}, -1};
  if (explicit_degrees) {
    c.degrees = *explicit_degrees;
  } else {
    SearchDegrees(spec, o, all_rows, options.q, &out.trials, &c.degrees, &c.board_total);
  }
  OutlierFit f = FitExcludingOutliers(c, all_rows, explicit_degrees.has_value());
  // Outliers bias the degree search towards low degrees, and the model error of a low degree
  // then makes good corners look like outliers: with outliers found, the search runs again
  // without them, and with a new choice the outlier rounds start again from every row.
  if (!explicit_degrees && !f.found.empty()) {
    std::vector<int> again;
    int again_total = -1;
    SearchDegrees(spec, o, f.rows, options.q, &out.trials, &again, &again_total);
    if (again != c.degrees || again_total != c.board_total) {
      c.degrees = again;
      c.board_total = again_total;
      f = FitExcludingOutliers(c, all_rows, false);
    }
  }
  outliers->insert(outliers->end(), f.found.begin(), f.found.end());
  out.outliers = static_cast<int>(f.found.size());
  out.degrees = c.degrees;
  out.board_total = c.board_total;
  out.fit = std::move(*f.t.fit);
  out.loo_rms = f.t.loo_rms;
  out.loo_max = f.t.loo.size() ? f.t.loo.cwiseAbs().maxCoeff() : 0.0;
  return out;
}

}  // namespace orthocal::plane
