#include "shape_search.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <string>
#include <utility>

#include <Eigen/Cholesky>
#include <Eigen/QR>

#include "alternation.h"
#include "orthocal/core/error.h"
#include "orthocal/core/model_selection.h"
#include "orthocal/core/parallel_for.h"

namespace orthocal::camera {
namespace {

using model::CoreProjection;

constexpr double kInfinity = std::numeric_limits<double>::infinity();
// The highest radial degree the search extends a shape to.
constexpr int kMaxRadial = 11;

// An orthonormal basis of the null space of A (m × (m − rank)): the coefficient directions the
// gauge leaves free, and of its row space (m × rank): those it fixes. With no rows, the identity
// and nothing.
Eigen::MatrixXd NullSpace(const Eigen::MatrixXd& a, int m) {
  if (a.rows() == 0) return Eigen::MatrixXd::Identity(m, m);
  Eigen::HouseholderQR<Eigen::MatrixXd> qr(a.transpose());
  const Eigen::MatrixXd q = qr.householderQ() * Eigen::MatrixXd::Identity(m, m);
  return q.rightCols(m - a.rows());
}
Eigen::MatrixXd RowSpace(const Eigen::MatrixXd& a, int m) {
  if (a.rows() == 0) return Eigen::MatrixXd(m, 0);
  Eigen::HouseholderQR<Eigen::MatrixXd> qr(a.transpose());
  return qr.householderQ() * Eigen::MatrixXd::Identity(m, a.rows());
}

// A view's residuals with the view left out of P, (I − H_GG)⁻¹ e_G per component. H = B Bᵀ /
// (q + n), B = U (I − Π) the basis at the points in the directions the gauge leaves free, and by
// Woodbury (I − H_GG)⁻¹ e_G = e_G + B_G ((q + n) I − B_Gᵀ B_G)⁻¹ B_Gᵀ e_G: a solve of the size
// of P, not of the view. Two ways to the same numbers, the cheaper for the fit: where the gauge
// fixes most directions (radial terms), B = U N in the free directions' coordinates, per
// component; where it fixes a few, one Gram matrix U_Gᵀ U_G per view serves both components,
// B_Gᵀ B_G = (I − Q Qᵀ) U_Gᵀ U_G (I − Q Qᵀ) with Q the fixed directions.
class LeftOutResiduals {
 public:
  LeftOutResiduals(const LensFit& f, double q)
      : f_(f), denominator_(q + static_cast<double>(f.rows.size())) {
    const int m = static_cast<int>(f.fit.values.cols());
    const Eigen::Index fixed =
        std::max(f.fit.constraint_rows[0].rows(), f.fit.constraint_rows[1].rows());
    by_component_ = 2 * fixed > m;
    for (size_t c = 0; c < 2; ++c) {
      if (by_component_)
        free_[c] = f.fit.values * NullSpace(f.fit.constraint_rows[c], m);
      else
        fixed_[c] = RowSpace(f.fit.constraint_rows[c], m);
    }
  }

  // The view's k rows from `first` (a view's rows are consecutive in the fit); false when the
  // view alone determines part of P.
  bool Of(Eigen::Index first, Eigen::Index k, Eigen::MatrixXd* r) const {
    r->resize(k, 2);
    const auto ug = f_.fit.values.middleRows(first, k);
    Eigen::MatrixXd gram;
    if (!by_component_) {
      gram = Eigen::MatrixXd::Zero(ug.cols(), ug.cols());
      gram.selfadjointView<Eigen::Lower>().rankUpdate(ug.transpose());
      gram.triangularView<Eigen::StrictlyUpper>() = gram.transpose().eval();
    }
    for (size_t c = 0; c < 2; ++c) {
      const auto e = f_.fit.residuals.col(static_cast<Eigen::Index>(c)).segment(first, k);
      if (by_component_) {
        const auto bg = free_[c].middleRows(first, k);
        Eigen::MatrixXd inner = -bg.transpose() * bg;
        inner.diagonal().array() += denominator_;
        const Eigen::LLT<Eigen::MatrixXd> llt(inner);
        if (llt.info() != Eigen::Success || llt.rcond() < 1e-12) return false;
        r->col(static_cast<Eigen::Index>(c)) = e + bg * llt.solve(bg.transpose() * e);
        continue;
      }
      const Eigen::MatrixXd& q = fixed_[c];
      const Eigen::MatrixXd gq = gram * q;  // P G P = G − Q (G Q)ᵀ − (G Q) Qᵀ + Q (Qᵀ G Q) Qᵀ
      Eigen::MatrixXd inner = -gram;
      inner.noalias() += q * gq.transpose();
      inner.noalias() += gq * q.transpose();
      inner.noalias() -= q * (q.transpose() * gq) * q.transpose();
      inner.diagonal().array() += denominator_;
      const Eigen::LLT<Eigen::MatrixXd> llt(inner);
      if (llt.info() != Eigen::Success || llt.rcond() < 1e-12) return false;
      Eigen::VectorXd bte = ug.transpose() * e;
      bte -= q * (q.transpose() * bte);
      Eigen::VectorXd w = llt.solve(bte);
      w -= q * (q.transpose() * w);
      r->col(static_cast<Eigen::Index>(c)) = e + ug * w;
    }
    return true;
  }

 private:
  const LensFit& f_;
  const double denominator_;
  bool by_component_ = true;
  std::array<Eigen::MatrixXd, 2> free_;   // U N per component, by component
  std::array<Eigen::MatrixXd, 2> fixed_;  // Q per component, otherwise
};

}  // namespace

double ViewCrossValidation(const std::vector<BoardView>& views, const LensFit& f, double q) {
  const std::vector<double> jac = PoseJacobians(views, f);
  double sum2 = 0;
  int count = 0;
  const LeftOutResiduals left_out(f, q);
  for (const auto& [vi, rows] : RowsByView(f)) {
    const int k = static_cast<int>(rows.size());
    Eigen::MatrixXd r;  // left-out residuals z − P̃
    if (!left_out.Of(rows.front(), k, &r)) return std::numeric_limits<double>::infinity();
    const Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, 6, Eigen::RowMajor>> j(
        &jac[12 * rows.front()], 2 * k, 6);
    // Halves by physical corner: the same corner at several levels stays in one half.
    const BoardView& v = views[static_cast<size_t>(vi)];
    std::vector<int> keys;
    for (int row : rows)
      keys.push_back(v.obs[static_cast<size_t>(f.rows[static_cast<size_t>(row)].second)].key);
    std::vector<int> sorted = keys;
    std::sort(sorted.begin(), sorted.end());
    sorted.erase(std::unique(sorted.begin(), sorted.end()), sorted.end());
    std::vector<int> half(static_cast<size_t>(k));
    for (int i = 0; i < k; ++i) {
      half[static_cast<size_t>(i)] =
          static_cast<int>(
              std::lower_bound(sorted.begin(), sorted.end(), keys[static_cast<size_t>(i)]) -
              sorted.begin()) %
          2;
    }
    for (int fit_half = 0; fit_half < 2; ++fit_half) {
      std::vector<int> fit_rows, score_rows;
      for (int i = 0; i < k; ++i)
        (half[static_cast<size_t>(i)] == fit_half ? fit_rows : score_rows).push_back(i);
      if (fit_rows.size() < 3 || score_rows.empty()) continue;
      Eigen::MatrixXd jf(2 * fit_rows.size(), 6);
      Eigen::VectorXd rf(2 * fit_rows.size());
      for (size_t i = 0; i < fit_rows.size(); ++i) {
        for (int c = 0; c < 2; ++c) {
          jf.row(static_cast<Eigen::Index>(2 * i + c)) = j.row(2 * fit_rows[i] + c);
          rf[static_cast<Eigen::Index>(2 * i + c)] = r(fit_rows[i], c);
        }
      }
      // r = z − P̃, and P̃ moves by J δ with the pose: δ minimises |r − J δ| on the fit half.
      const Eigen::VectorXd delta = jf.colPivHouseholderQr().solve(rf);
      for (int i : score_rows) {
        const double dx = r(i, 0) - j.row(2 * i).dot(delta);
        const double dy = r(i, 1) - j.row(2 * i + 1).dot(delta);
        sum2 += dx * dx + dy * dy;
        ++count;
      }
    }
  }
  return count ? std::sqrt(sum2 / count) : std::numeric_limits<double>::infinity();
}

ShapeSearch::ShapeSearch(const std::vector<BoardView>& views, const Gauge& gauge,
                         const CameraCalibrationOptions& options, int max_level_degree,
                         std::vector<CameraDegreeTrial>* trials)
    : views_(views),
      gauge_(gauge),
      options_(options),
      max_level_degree_(max_level_degree),
      points_(UsedPoints(views)),
      trials_(trials) {}

LensShape ShapeSearch::Full(const LensShape& start) { return Run(start, std::nullopt); }

LensShape ShapeSearch::Around(const LensShape& around) { return Run(around, around); }

ShapeSearch::Key ShapeSearch::KeyOf(const LensShape& s) {
  return std::make_tuple(static_cast<int>(s.core), s.degree, s.radial, s.level_degree);
}

LensShape ShapeSearch::ShapeOf(const Key& k) {
  return {static_cast<CoreProjection>(std::get<0>(k)), std::get<1>(k), std::get<2>(k),
          std::get<3>(k)};
}

bool ShapeSearch::Allowed(const LensShape& s) const {
  if (options_.degree && s.degree != *options_.degree) return false;
  if (options_.radial_degree && s.radial != std::max(s.degree, *options_.radial_degree))
    return false;
  return s.degree >= 1 && s.degree <= std::max(options_.max_degree, options_.degree.value_or(0)) &&
         s.radial >= s.degree && s.radial <= std::max(kMaxRadial, s.degree);
}

double ShapeSearch::Evaluate(const LensShape& s) const {
  if (LensTerms(s) * 4 > points_) return kInfinity;
  try {
    return ViewCrossValidation(views_, FitLens(views_, s, gauge_, options_.q, true), options_.q);
  } catch (const NumericalFailure&) {
    return kInfinity;  // the views at these poses cannot support this shape
  }
}

void ShapeSearch::Prefetch(const std::vector<LensShape>& shapes) {
  std::vector<LensShape> todo;
  for (const LensShape& s : shapes) {
    if (Allowed(s) && !tried_.count(KeyOf(s)) && !ahead_.count(KeyOf(s))) {
      todo.push_back(s);
      ahead_[KeyOf(s)] = kInfinity;
    }
  }
  std::vector<double> scores(todo.size());
  ParallelFor(static_cast<int>(todo.size()), [&](int i) {
    scores[static_cast<size_t>(i)] = Evaluate(todo[static_cast<size_t>(i)]);
  });
  for (size_t i = 0; i < todo.size(); ++i) ahead_[KeyOf(todo[i])] = scores[i];
}

double ShapeSearch::Consider(const LensShape& s) {
  if (!Allowed(s)) return kInfinity;
  const Key key = KeyOf(s);
  if (!tried_.count(key)) {
    const double score = ScoreOf(s);
    tried_[key] = score;
    if (std::isfinite(score))
      trials_->push_back({s.core, s.degree, s.radial, s.level_degree, LensTerms(s), score});
  }
  const double score = tried_[key];
  if (score < best_score_) best_score_ = score, best_ = s;
  return score;
}

// Every core at a few shapes first; the cores within 3 % of the best go on to the full scan (the
// core matters by whole factors where it matters at all).
std::vector<CoreProjection> ShapeSearch::SampleCores(const std::vector<CoreProjection>& cores,
                                                     int k) {
  if (cores.size() <= 1) return cores;
  std::map<CoreProjection, double> sampled;
  const std::vector<std::pair<int, int>> samples = {{3, 3}, {5, 5}, {7, 7}, {3, 7}, {1, 9}};
  std::vector<LensShape> sample_shapes;
  for (CoreProjection core : cores) {
    for (const auto& [d, r] : samples) sample_shapes.push_back({core, d, r, k});
  }
  Prefetch(sample_shapes);
  for (CoreProjection core : cores) {
    sampled[core] = kInfinity;
    for (const auto& [d, r] : samples) {
      sampled[core] = std::min(sampled[core], Consider({core, d, r, k}));
    }
  }
  std::vector<CoreProjection> kept;
  for (CoreProjection core : cores) {
    if (sampled[core] <= 1.03 * best_score_) kept.push_back(core);
  }
  return kept;
}

double ShapeSearch::ScoreOf(const LensShape& s) const {
  if (!Allowed(s)) return kInfinity;
  const auto tried = tried_.find(KeyOf(s));
  if (tried != tried_.end()) return tried->second;
  const auto ahead = ahead_.find(KeyOf(s));
  return ahead != ahead_.end() ? ahead->second : Evaluate(s);
}

// The degrees a core's scan still needs, walked on the scores known so far: the first it lacks
// and the rest of its reach from there (none when it has them all).
std::vector<LensShape> ShapeSearch::DegreesNeeded(CoreProjection core, int k) const {
  double best = kInfinity;
  int best_degree = 0;
  for (int d = 1; d <= options_.max_degree; ++d) {
    if (d > 7 && d - best_degree > 4) break;
    const LensShape s{core, d, d, k};
    if (Allowed(s) && !tried_.count(KeyOf(s)) && !ahead_.count(KeyOf(s))) {
      std::vector<LensShape> needed;
      for (int e = d; e <= std::min(options_.max_degree, std::max(d, best_degree + 4)); ++e)
        needed.push_back({core, e, e, k});
      return needed;
    }
    const double score = ScoreOf(s);
    if (score < best) best = score, best_degree = d;
  }
  return {};
}

// Every total degree of each kept core, up to 7 always and beyond while within 4 of its best:
// the scores computed ahead for every core at once until no scan needs more, then considered in
// order.
void ShapeSearch::ScanDegrees(const std::vector<CoreProjection>& kept, int k) {
  core_best_.clear();
  core_best_degree_.clear();
  std::vector<LensShape> scan;  // degrees up to 7 are always scanned
  for (CoreProjection core : kept) {
    for (int d = 1; d <= std::min(7, options_.max_degree); ++d) scan.push_back({core, d, d, k});
  }
  Prefetch(scan);
  for (;;) {
    std::vector<LensShape> needed;
    for (CoreProjection core : kept) {
      const std::vector<LensShape> more = DegreesNeeded(core, k);
      needed.insert(needed.end(), more.begin(), more.end());
    }
    if (needed.empty()) break;
    Prefetch(needed);
  }
  for (CoreProjection core : kept) {
    core_best_[core] = kInfinity;
    for (int d = 1; d <= options_.max_degree; ++d) {
      if (d > 7 && d - core_best_degree_[core] > 4) break;
      const double score = Consider({core, d, d, k});
      if (score < core_best_[core]) core_best_[core] = score, core_best_degree_[core] = d;
    }
  }
}

// Radial extensions of the low total degrees of the cores within 3× the best, until two in a row
// bring nothing. The lines do not depend on each other: each is walked on its own core, and the
// walks are then considered in order.
void ShapeSearch::ScanRadial(const std::vector<CoreProjection>& kept, int k) {
  std::vector<LensShape> lines;       // (core, d, d, k) for every line
  std::vector<LensShape> extensions;  // the first two radial degrees of each line are always tried
  for (CoreProjection core : kept) {
    if (!(core_best_[core] <= 3 * best_score_)) continue;
    for (int d = 1; d <= std::min(5, core_best_degree_[core]); ++d) {
      const int r0 = d + 1 + (d % 2 == 0 ? 0 : 1);
      lines.push_back({core, d, d, k});
      extensions.push_back({core, d, r0, k});
      extensions.push_back({core, d, r0 + 2, k});
    }
  }
  Prefetch(extensions);
  std::vector<std::vector<std::pair<LensShape, double>>> walks(lines.size());
  ParallelFor(static_cast<int>(lines.size()), [&](int i) {
    const LensShape& line = lines[static_cast<size_t>(i)];
    const auto found = tried_.find(KeyOf(line));
    double line_best = found != tried_.end() ? found->second : kInfinity;
    int misses = 0;
    for (int r = line.degree + 1 + (line.degree % 2 == 0 ? 0 : 1); r <= kMaxRadial && misses < 2;
         r += 2) {
      const LensShape s{line.core, line.degree, r, k};
      const double score = ScoreOf(s);
      walks[static_cast<size_t>(i)].push_back({s, score});
      if (score < line_best)
        line_best = score, misses = 0;
      else
        ++misses;
    }
  });
  for (const auto& walk : walks) {
    for (const auto& [s, score] : walk) {
      if (!tried_.count(KeyOf(s))) ahead_.emplace(KeyOf(s), score);
      Consider(s);
    }
  }
}

LensShape ShapeSearch::Run(const LensShape& start, const std::optional<LensShape>& around) {
  std::vector<CoreProjection> cores;
  if (options_.core) {
    cores = {*options_.core};
  } else if (around) {
    cores = {around->core};
  } else {
    if (WidestRay(views_) < kPinholeMaxAngle) cores.push_back(CoreProjection::kPinhole);
    cores.push_back(CoreProjection::kEquidistant);
    cores.push_back(CoreProjection::kStereographic);
  }
  std::vector<int> levels;
  for (int k = 0; k <= max_level_degree_; ++k) {
    if (!options_.level_degree || k == *options_.level_degree) levels.push_back(k);
  }
  tried_.clear();
  ahead_.clear();
  best_ = start;
  if (std::find(levels.begin(), levels.end(), best_.level_degree) == levels.end())
    best_.level_degree = levels.front();
  best_score_ = kInfinity;
  // Explicit degrees are candidates of their own.
  const int fixed_degree = options_.degree.value_or(0);
  const int fixed_radial =
      options_.radial_degree ? std::max(fixed_degree, *options_.radial_degree) : fixed_degree;
  for (int round = 0; round < 2; ++round) {
    const int k = best_.level_degree;
    if (around) {
      std::vector<LensShape> near;
      for (int d = around->degree - 1; d <= around->degree + 1; ++d) {
        for (int r = around->radial - 2; r <= around->radial + 2; r += 2)
          near.push_back({around->core, d, std::max(d, r), k});
      }
      Prefetch(near);
      for (const LensShape& s : near) Consider(s);
    } else if (fixed_degree > 0) {
      std::vector<LensShape> fixed;
      for (CoreProjection core : cores) fixed.push_back({core, fixed_degree, fixed_radial, k});
      Prefetch(fixed);
      for (const LensShape& s : fixed) Consider(s);
    } else {
      const std::vector<CoreProjection> kept = SampleCores(cores, k);
      ScanDegrees(kept, k);
      ScanRadial(kept, k);
    }
    std::vector<LensShape> level_shapes;
    for (int level : levels)
      level_shapes.push_back({best_.core, best_.degree, best_.radial, level});
    Prefetch(level_shapes);
    for (const LensShape& s : level_shapes) Consider(s);
    if (best_.level_degree == k) break;
  }
  if (!std::isfinite(best_score_)) {
    if (options_.degree) {
      throw InputError("degree " + std::to_string(*options_.degree) +
                       " cannot be fitted to these views: with any one of them left out, " +
                       "the others do not determine its terms; lower it or add views");
    }
    throw InputError("too few corners to fit the lens (" + std::to_string(points_) +
                     " observations); add views or lower the degree");
  }
  return ShapeOf(FewestTermsWithin(tried_, KeyOf(best_), best_score_, kLensShapeTolerance,
                                   [](const Key& k) { return LensTerms(ShapeOf(k)); }));
}

}  // namespace orthocal::camera
