#include "lens_outliers.h"

#include <cmath>
#include <cstdio>
#include <map>
#include <string>
#include <vector>

#include "orthocal/core/error.h"
#include "orthocal/core/fixed_text.h"
#include "orthocal/core/model_selection.h"
#include "orthocal/core/robust_statistics.h"
#include "orthocal/core/scattered_fit.h"

namespace orthocal::camera {

int MarkOutliers(std::vector<BoardView>* views, const detect::ManifestDetection& detections,
                 const LensFit& f, const CameraCalibrationOptions& options,
                 std::vector<model::Outlier>* outliers, std::vector<std::string>* notes) {
  int found = 0;
  // Views far beyond the rest.
  const std::map<int, double> rms = ViewRms(f);
  std::vector<double> all;
  for (const auto& [v, r] : rms) all.push_back(r);
  const double median = UpperMedian(all);
  const double spread = MadSpread(all, median);
  for (const auto& [vi, r] : rms) {
    BoardView& v = (*views)[static_cast<size_t>(vi)];
    if (all.size() >= 4 && r > 3 * median && r > median + 10 * spread) {
      v.excluded = true;
      v.note = "excluded: RMS " + Fixed(r, 3) + " px, beyond 3x the median view's " +
               Fixed(median, 3) + " px";
      notes->push_back("view " + v.id + " " + v.note);
      ++found;
    }
  }
  if (found > 0) return found;  // refit without them before judging single corners
  // Single corners: residuals over their own spread under the gauge, e / sqrt(1 − h), per
  // component.
  const Eigen::MatrixXd student = StudentisedResiduals(f.fit);
  for (int c = 0; c < 2; ++c) {
    const Eigen::VectorXd column = student.col(c);
    const double sigma =
        MadSigma(std::vector<double>(column.data(), column.data() + column.size()));
    if (!(sigma > 0)) continue;
    for (size_t r = 0; r < f.rows.size(); ++r) {
      const Eigen::Index i = static_cast<Eigen::Index>(r);
      if (std::abs(student(i, c)) <= options.outlier_sigma * sigma) continue;
      BoardView& v = (*views)[static_cast<size_t>(f.rows[r].first)];
      Observation& o = v.obs[static_cast<size_t>(f.rows[r].second)];
      if (!o.used) continue;
      o.used = false;
      model::Outlier x;
      x.component = c == 0 ? "pixel_x" : "pixel_y";
      x.image = detections.captures[static_cast<size_t>(o.capture)].image;
      x.tag_id = o.tag;
      x.corner = o.corner;
      x.board_x = o.board.x();
      x.board_y = o.board.y();
      x.level = o.level;
      x.loo_residual = student(i, c);
      x.sigma = sigma;
      outliers->push_back(x);
      ++found;
    }
  }
  // A view left with too few corners goes too.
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
  auto mark = [&](LensEstimate* s) {
    return MarkOutliers(&s->views, detections,
                        FitLens(s->views, s->shape, s->gauge, options.q, true), options,
                        &s->outliers, &s->notes);
  };
  auto keep = [&](int found, const LensEstimate& before) {
    if (found > kMaxOutlierFraction * UsedPoints(before.views)) return false;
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
    e->notes.push_back(std::to_string(r.taken_back) + " corners lie beyond " +
                       Fixed(options.outlier_sigma, 1) +
                       " robust sigmas, too many to be outliers (over 5 %); none were excluded: "
                       "the lens model may not suit these views");
  }
  return r.rounds > 0;
}

}  // namespace orthocal::camera
