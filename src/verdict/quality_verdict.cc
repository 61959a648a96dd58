#include "orthocal/verdict/quality_verdict.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <set>
#include <tuple>

#include <Eigen/Geometry>

namespace orthocal::verdict {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

std::string Format(const char* format, double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, format, v);
  return buf;
}

// Higher is better: pass at ≥ pass_at, warn at ≥ warn_at, fail below.
std::string AtLeast(double v, double pass_at, double warn_at) {
  return v >= pass_at ? "pass" : v >= warn_at ? "warn" : "fail";
}
// Lower is better.
std::string AtMost(double v, double pass_at, double warn_at) {
  return v <= pass_at ? "pass" : v <= warn_at ? "warn" : "fail";
}

QualityCheck NotApplicable(const std::string& name, const std::string& why) {
  return {name, "n/a", kNaN, "", "", why};
}

void Finish(Verdict* v) {
  int worst = 0;
  for (const QualityCheck& c : v->checks)
    worst = std::max(worst, c.status == "fail" ? 2 : c.status == "warn" ? 1 : 0);
  v->status = worst == 2 ? "fail" : worst == 1 ? "warn" : "pass";
}

// The polygon's area (shoelace).
double Area(const std::vector<Eigen::Vector2d>& hull) {
  double a = 0;
  for (size_t i = 0; i < hull.size(); ++i) {
    const Eigen::Vector2d& p = hull[i];
    const Eigen::Vector2d& q = hull[(i + 1) % hull.size()];
    a += p.x() * q.y() - q.x() * p.y();
  }
  return 0.5 * std::abs(a);
}

QualityCheck Coverage(double fraction, const std::string& what) {
  QualityCheck c{"coverage", AtLeast(fraction, 0.5, 0.25), fraction,
                 "fraction", "pass >= 0.5, warn >= 0.25",  ""};
  c.detail = Format("%.0f %% of the frame lies inside ", 100 * fraction) + what;
  if (c.status != "pass") {
    c.detail +=
        "; outside it the maps extrapolate: move the board (or the camera) to fill more of the "
        "frame, corners "
        "and edges too";
  }
  return c;
}

QualityCheck HeldOut(double held_out, double fit, const std::string& what) {
  const double ratio = fit > 0 ? held_out / fit : kNaN;
  QualityCheck c{"held_out",
                 std::isfinite(ratio) ? AtMost(ratio, 2.0, 4.0) : "warn",
                 ratio,
                 "ratio",
                 "pass <= 2, warn <= 4",
                 ""};
  c.detail = "held-out " + what + " RMS " + Format("%.4f", held_out) + " px against the fit's " +
             Format("%.4f", fit) + " px";
  if (c.status != "pass")
    c.detail += ": the model follows the noise; fewer degrees, or more and better spread corners";
  return c;
}

QualityCheck Outliers(int excluded, int observations) {
  const double f = observations > 0 ? static_cast<double>(excluded) / observations : 0.0;
  QualityCheck c{"outliers", AtMost(f, 0.01, 0.05), f, "fraction", "pass <= 1 %, warn <= 5 %", ""};
  c.detail = std::to_string(excluded) + " of " + std::to_string(observations) +
             " observations excluded as outliers";
  if (c.status != "pass")
    c.detail += ": look at them in the report (blur, glare, a bent or moving board)";
  return c;
}

using Kept = std::vector<const detect::CaptureDetection*>;

// Residual against the noise of repeated captures (the pure error of the corners observed more
// than once at one level), and the leave-one-tag-out figure against the fit.
void AddResidualChecks(const plane::Calibration& cal, const Kept& kept, Verdict* v) {
  const plane::FittedComponent* px = cal.Forward("pixel_x");
  const plane::FittedComponent* py = cal.Forward("pixel_y");
  if (px && py) {
    std::map<std::tuple<int, int, double>, std::vector<Eigen::Vector2d>> repeats;
    for (const auto* c : kept) {
      for (const auto& k : c->detection.corners)
        repeats[{k.tag_id, k.corner, c->level}].emplace_back(k.pixel_x, k.pixel_y);
    }
    double ss = 0;
    int dof = 0;
    for (const auto& [key, obs] : repeats) {
      if (obs.size() < 2) continue;
      Eigen::Vector2d mean = Eigen::Vector2d::Zero();
      for (const auto& o : obs) mean += o;
      mean /= static_cast<double>(obs.size());
      for (const auto& o : obs) ss += (o - mean).squaredNorm();
      dof += 2 * static_cast<int>(obs.size() - 1);
    }
    const double rms =
        std::hypot(px->fit.diagnostics()[0].rms, py->fit.diagnostics()[0].rms) / std::sqrt(2.0);
    if (dof >= 20) {
      const double noise = std::sqrt(ss / dof);
      const double ratio = noise > 0 ? rms / noise : kNaN;
      QualityCheck c{"residual",
                     std::isfinite(ratio) ? AtMost(ratio, 1.5, 3.0) : "pass",
                     ratio,
                     "ratio",
                     "pass <= 1.5, warn <= 3",
                     ""};
      c.detail = "geometric residual " + Format("%.4f", rms) +
                 " px per component against the repeat captures' noise " + Format("%.4f", noise) +
                 " px";
      if (c.status != "pass")
        c.detail += ": the polynomial misses a real distortion; let the degrees search go higher";
      v->checks.push_back(c);
    } else {
      QualityCheck c{"residual",
                     AtMost(rms, 0.3, 1.0),
                     rms,
                     "px",
                     "no repeat captures: pass <= 0.3 px, warn <= 1 px",
                     ""};
      c.detail = "geometric residual " + Format("%.4f", rms) +
                 " px per component (no repeated captures to measure the noise against: take two "
                 "per level)";
      v->checks.push_back(c);
    }
    const double loo = std::hypot(px->loo_rms, py->loo_rms) / std::sqrt(2.0);
    v->checks.push_back(HeldOut(loo, rms, "tag (leave one tag out)"));
  }
}

// Each capture's white against the other captures at its level, and the order of the levels.
QualityCheck LevelsCheck(const plane::Calibration& cal, const Kept& kept) {
  std::map<double, std::vector<double>> white;
  for (const auto* c : kept) {
    if (c->white_level) white[c->level].push_back(*c->white_level);
  }
  int level_exclusions = 0;
  for (const plane::ExcludedCapture& e : cal.excluded_captures)
    level_exclusions += e.reason.find("level") != std::string::npos;
  if (white.empty())
    return NotApplicable("levels", "no white-gap intensities (a chessboard, or no gaps sampled)");
  double spread = 0;
  std::string where;
  double previous = -1;
  bool ordered = true;
  for (auto& [level, w] : white) {
    std::sort(w.begin(), w.end());
    const double median = w[w.size() / 2];
    if (median > 0 && w.size() > 1) {
      const double s = (w.back() - w.front()) / median;
      if (s > spread) {
        spread = s;
        where = Format("level %g", level);
      }
    }
    ordered &= median > previous;
    previous = median;
  }
  QualityCheck c{
      "levels",
      spread <= 0.05 && ordered && level_exclusions == 0 ? "pass" : "fail",
      spread,
      "fraction",
      "pass when captures at one level agree within 5 % and brighter levels read brighter",
      ""};
  c.detail = "the captures' white agree within " + Format("%.1f %%", 100 * spread) +
             " at each level" + (where.empty() ? "" : " (widest at " + where + ")");
  if (!ordered) c.detail += "; a higher level reads darker than a lower one";
  if (level_exclusions > 0)
    c.detail += "; " + std::to_string(level_exclusions) + " capture(s) left out for their level";
  if (c.status == "fail")
    c.detail +=
        ": check each capture's level in the manifest, and that exposure and gain were locked";
  return c;
}

// The intensity samples left out clipped, against all.
QualityCheck SaturationCheck(const Kept& kept) {
  int clipped = 0, sampled = 0;
  for (const auto* c : kept) {
    clipped += c->intensity_excluded;
    for (const auto& k : c->detection.corners)
      sampled += k.intensity ? detect::kFlatWindowPixels : 0;
  }
  if (sampled == 0) return NotApplicable("saturation", "no intensities sampled");
  const double f = static_cast<double>(clipped) / (sampled + clipped);
  QualityCheck c{"saturation", AtMost(f, 0.005, 0.02),       f,
                 "fraction",   "pass <= 0.5 %, warn <= 2 %", ""};
  c.detail = Format("%.2f %% of the intensity samples were clipped (0 or full scale)", 100 * f);
  if (c.status != "pass")
    c.detail +=
        ": lower the exposure or the brightest level until the white stays below full scale";
  return c;
}

}  // namespace

Verdict PlaneVerdict(const plane::Calibration& cal, const detect::ManifestDetection& detections) {
  Verdict v;
  std::set<std::string> excluded;
  for (const plane::ExcludedCapture& e : cal.excluded_captures) excluded.insert(e.image);
  std::vector<const detect::CaptureDetection*> kept;
  for (const detect::CaptureDetection& c : detections.captures) {
    if (!excluded.count(c.image)) kept.push_back(&c);
  }

  // Coverage: the hull of every corner seen.
  std::vector<Eigen::Vector2d> pixels;
  for (const auto* c : kept) {
    for (const auto& k : c->detection.corners) pixels.emplace_back(k.pixel_x, k.pixel_y);
  }
  const double frame = static_cast<double>(cal.width) * cal.height;
  v.checks.push_back(
      Coverage(frame > 0 ? Area(model::ConvexHull(pixels)) / frame : 0.0, "the board's corners"));

  AddResidualChecks(cal, kept, &v);
  v.checks.push_back(NotApplicable("views", "one board pose (a plane model): views do not apply"));
  v.checks.push_back(NotApplicable("tilt", "one board pose (a plane model): tilts do not apply"));
  int excluded_obs = 0;
  for (const plane::FittedComponent& c : cal.forward)
    excluded_obs = std::max(excluded_obs, c.outliers);
  v.checks.push_back(Outliers(excluded_obs, cal.observations));

  // Levels: each capture's white against the other captures at its level, and the order of the
  // levels; captures the screening left out for their level count as a fail of the set as given.
  v.checks.push_back(LevelsCheck(cal, kept));

  // Saturation: the intensity samples (5 × 5 pixels a corner in the flats) left out clipped.
  v.checks.push_back(SaturationCheck(kept));
  Finish(&v);
  return v;
}

Verdict CameraVerdict(const model::CameraModel& m) {
  Verdict v;
  const model::CameraSummary& s = m.summary;
  v.checks.push_back(Coverage(s.coverage, "some view's corners"));
  {
    QualityCheck c{"residual",
                   AtMost(s.rms, 0.3, 1.0),
                   s.rms,
                   "px",
                   "no repeat captures: pass <= 0.3 px, warn <= 1 px",
                   ""};
    c.detail = "reprojection RMS " + Format("%.4f", s.rms) + " px (Euclidean)";
    if (s.noise_sigma)
      c.detail += ", noise estimate " + Format("%.4f", *s.noise_sigma) + " px per component";
    if (c.status != "pass") c.detail += ": look for blurred views or a board that is not flat";
    v.checks.push_back(c);
  }
  v.checks.push_back(HeldOut(s.view_cv_rms, s.rms, "view (cross-validation)"));
  std::vector<Eigen::Vector3d> normals;
  for (const model::CameraView& view : m.views) {
    if (!view.excluded) normals.push_back(view.camera_from_board.RotationMatrix().col(2));
  }
  const int n = static_cast<int>(normals.size());
  {
    QualityCheck c{"views", AtLeast(n, 10, 6),       static_cast<double>(n),
                   "views", "pass >= 10, warn >= 6", ""};
    c.detail = std::to_string(n) + " views used";
    if (c.status != "pass")
      c.detail += ": take more views, spread over the frame and tilted in different directions";
    v.checks.push_back(c);
  }
  double widest = 0;
  for (int i = 0; i < n; ++i) {
    for (int j = i + 1; j < n; ++j) {
      widest = std::max(
          widest, std::acos(std::clamp(normals[i].dot(normals[j]), -1.0, 1.0)) * 180.0 / M_PI);
    }
  }
  {
    QualityCheck c{"tilt", AtLeast(widest, 20, 10),          widest,
                   "deg",  "pass >= 20 deg, warn >= 10 deg", ""};
    c.detail = Format("the views' boards differ in tilt by up to %.1f deg", widest);
    if (c.status != "pass") {
      c.detail +=
          ": with one tilt the focal length and the distortion trade against the distance; tilt "
          "the board "
          "30-45 deg to the left, right, up and down";
    }
    v.checks.push_back(c);
  }
  v.checks.push_back(Outliers(static_cast<int>(m.outliers.size()),
                              s.observations + static_cast<int>(m.outliers.size())));
  if (m.photometry) {
    // The model's own error against the true levels, not the samples' scatter (which is noise,
    // and would fail a good model on an 8-bit camera's dark levels).
    const model::FramePhotometry& p = *m.photometry;
    const double r = p.level_error;
    QualityCheck c{"levels",
                   AtMost(r, 0.01, 0.03),
                   r,
                   "fraction",
                   "level error (the model's, against the true levels): pass <= 1 %, warn <= 3 % "
                   "or where two levels' intensities lie far apart",
                   ""};
    c.detail =
        Format("the photometry's level error is %.2f %% RMS", 100 * r) +
        Format(" (held-out views' samples %.2f %%, with their own scatter)", 100 * p.level_cv_rms);
    if (p.response_assumed && c.status == "pass") {
      c.status = "warn";
      c.detail +=
          "; but the two levels' intensities lie further apart than vignetting spreads each, so "
          "the response between them is assumed, not measured: capture a third level between them";
    } else if (c.status != "pass") {
      c.detail += p.flats == 0
                      ? ": capture flats (the board lit white) or a third level"
                      : ": check the flats' levels, and that exposure and gain were locked";
    }
    v.checks.push_back(c);
  } else {
    v.checks.push_back(NotApplicable("levels", "no photometry (no flats at two levels)"));
  }
  v.checks.push_back(NotApplicable("saturation", "not measured for a camera model"));
  Finish(&v);
  return v;
}

}  // namespace orthocal::verdict
