#include "lens_outliers.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "orthocal/core/error.h"
#include "orthocal/core/fixed_text.h"
#include "orthocal/core/model_selection.h"
#include "orthocal/core/robust_statistics.h"
#include "orthocal/core/scattered_fit.h"

namespace orthocal::camera {

namespace {

// A view is excluded when more than this fraction of its corners are outliers: most of it
// disagrees with the rest (another board, or a board that moved), not a few bad corners.
constexpr double kViewOutlierFraction = 0.5;

model::Outlier OutlierOf(const detect::ManifestDetection& detections, const Observation& o, int c,
                         double residual, double sigma) {
  model::Outlier x;
  x.component = c == 0 ? "pixel_x" : "pixel_y";
  x.image = detections.captures[static_cast<size_t>(o.capture)].image;
  x.tag_id = o.tag;
  x.corner = o.corner;
  x.board_x = o.board.x();
  x.board_y = o.board.y();
  x.level = o.level;
  x.loo_residual = residual;
  x.sigma = sigma;
  return x;
}

// The corners excluded earlier, in views still used, whose residual at this fit and pose is back
// within the threshold (an excluded corner is out of the fit: its residual is its leave-out
// residual, as the studentised one is of a corner in it): a few displaced corners pull their
// view's pose, and the corners next to them look bad only until they are gone.
int Restore(std::vector<BoardView>* views, const LensFit& f, const double* threshold,
            const detect::ManifestDetection& detections, std::vector<model::Outlier>* outliers) {
  const Lens lens = f.lens();
  int restored = 0;
  for (BoardView& v : *views) {
    if (v.excluded) continue;
    double pose[6];
    PoseArray(v.pose, pose);
    for (Observation& o : v.obs) {
      if (o.used) continue;
      ViewCorners one;
      one.board = {o.board};
      one.level = {o.level};
      one.pixel = {o.pixel};
      double r[2];
      ViewResiduals(lens, one, pose, r, nullptr, nullptr);
      if (!(std::abs(r[0]) <= threshold[0] && std::abs(r[1]) <= threshold[1])) continue;
      o.used = true;
      const std::string image = detections.captures[static_cast<size_t>(o.capture)].image;
      outliers->erase(std::remove_if(outliers->begin(), outliers->end(),
                                     [&](const model::Outlier& x) {
                                       return x.image == image && x.tag_id == o.tag &&
                                              x.corner == o.corner && x.level == o.level;
                                     }),
                      outliers->end());
      ++restored;
    }
  }
  return restored;
}

}  // namespace

int MarkOutliers(std::vector<BoardView>* views, const detect::ManifestDetection& detections,
                 const LensFit& f, const CameraCalibrationOptions& options,
                 std::vector<model::Outlier>* outliers, std::vector<std::string>* notes) {
  // Every corner judged by its residual over its own spread under the gauge, e / sqrt(1 − h), per
  // component, against the robust sigma of all of them.
  const Eigen::MatrixXd student = StudentisedResiduals(f.fit);
  double sigma[2] = {0, 0};
  for (int c = 0; c < 2; ++c) {
    const Eigen::VectorXd column = student.col(c);
    sigma[c] = MadSigma(std::vector<double>(column.data(), column.data() + column.size()));
  }
  auto beyond = [&](size_t r, int c) {
    return sigma[c] > 0 &&
           std::abs(student(static_cast<Eigen::Index>(r), c)) > options.outlier_sigma * sigma[c];
  };
  std::map<int, int> rows_of, flagged_of;
  for (size_t r = 0; r < f.rows.size(); ++r) {
    ++rows_of[f.rows[r].first];
    flagged_of[f.rows[r].first] += beyond(r, 0) || beyond(r, 1) ? 1 : 0;
  }
  // Views most of whose corners disagree go whole.
  int found = 0;
  const std::map<int, double> rms = ViewRms(f);
  for (const auto& [vi, n] : rows_of) {
    const int flagged = flagged_of[vi];
    if (flagged <= kViewOutlierFraction * n) continue;
    BoardView& v = (*views)[static_cast<size_t>(vi)];
    v.excluded = true;
    v.note = "excluded: " + std::to_string(flagged) + " of its " + std::to_string(n) +
             " corner observations lie beyond " + Fixed(options.outlier_sigma, 1) +
             " robust sigmas (RMS " + Fixed(rms.at(vi), 3) +
             " px): another board, or a board that moved";
    notes->push_back("view " + v.id + " " + v.note);
    ++found;
  }
  if (found > 0) return found;  // refit without them before judging single corners
  // Corners excluded in an earlier round that fit again go back in first.
  const double threshold[2] = {options.outlier_sigma * sigma[0], options.outlier_sigma * sigma[1]};
  found = Restore(views, f, threshold, detections, outliers);
  if (found > 0) return found;
  // Single corners.
  for (size_t r = 0; r < f.rows.size(); ++r) {
    BoardView& v = (*views)[static_cast<size_t>(f.rows[r].first)];
    Observation& o = v.obs[static_cast<size_t>(f.rows[r].second)];
    for (int c = 0; c < 2 && o.used; ++c) {
      if (!beyond(r, c)) continue;
      o.used = false;
      outliers->push_back(
          OutlierOf(detections, o, c, student(static_cast<Eigen::Index>(r), c), sigma[c]));
      ++found;
    }
  }
  // A view left with too few corners goes too, named as such.
  for (BoardView& v : *views) {
    if (!v.excluded && v.used_count() < kMinViewCorners) {
      v.excluded = true;
      v.note = "excluded: fewer than " + std::to_string(kMinViewCorners) +
               " corners left after the outliers";
      notes->push_back("view " + v.id + " " + v.note);
    }
  }
  return found;
}

bool ExcludeOutliers(LensEstimate* e, int rounds, const detect::ManifestDetection& detections,
                     const CameraCalibrationOptions& options, const Progress& say) {
  if (!(options.outlier_sigma > 0)) return false;
  auto mark = [&](LensEstimate* s) {  // at the converged fit, which has its basis values
    std::optional<LensFit> refit;
    return MarkOutliers(&s->views, detections,
                        WithValues(s->fit, s->views, s->gauge, options.q, &refit), options,
                        &s->outliers, &s->notes);
  };
  auto keep = [&](int found, const LensEstimate& before) {
    // A round judges views or corners; either way, too many at once is the model's fault.
    const int views = UsedViews(before.views) - UsedViews(e->views);
    if (views > std::max(1.0, kMaxOutlierViewFraction * UsedViews(before.views))) return false;
    if (found - views > kMaxOutlierFraction * UsedPoints(before.views)) return false;
    if (UsedViews(e->views) < 2) {
      throw InputError(detections.manifest +
                       ": fewer than 2 views are left after excluding outliers");
    }
    return true;
  };
  auto refit = [&](LensEstimate* s, int found) {
    say(std::to_string(found) + " outlier" + (found > 1 ? "s" : "") + " excluded; re-converging");
    Converge(s, options, say);
    return true;
  };
  const OutlierRounds r = RunOutlierRounds(e, rounds, mark, keep, refit);
  if (r.taken_back > 0) {
    e->notes.push_back(std::to_string(r.taken_back) + " corners or views lie beyond " +
                       Fixed(options.outlier_sigma, 1) +
                       " robust sigmas, too many to be outliers (over 5 % of the corners or a "
                       "quarter of the views); none were excluded: the lens model may not suit "
                       "these views");
  }
  return r.rounds > 0;
}

}  // namespace orthocal::camera
