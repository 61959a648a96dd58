#include "orthocal/compare/comparison.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <set>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "orthocal/classical/opencv_camera.h"
#include "orthocal/classical/response_curve.h"
#include "orthocal/core/error.h"
#include "orthocal/core/robust_statistics.h"
#include "orthocal/crosscheck/ceres_polynomial_fit.h"
#include "orthocal/detect/corner_observations.h"
#include "orthocal/io/image_io.h"
#include "photometry_comparison.h"
#include "rig_comparison.h"
#include "scoring.h"
#include "view_comparison.h"

namespace orthocal::compare {
namespace {

// One corner observation.
using Obs = detect::CornerObservation;

// The detections without the corners of `drop` tags, or without the captures at `drop_level`.
detect::ManifestDetection WithoutTags(const detect::ManifestDetection& d,
                                      const std::set<int>& drop) {
  detect::ManifestDetection out = d;
  for (detect::CaptureDetection& c : out.captures) {
    auto& corners = c.detection.corners;
    corners.erase(
        std::remove_if(corners.begin(), corners.end(),
                       [&](const detect::DetectedCorner& k) { return drop.count(k.tag_id) > 0; }),
        corners.end());
  }
  return out;
}

// ---------------------------------------------------------------------------------------------
// Geometry.

struct GeometryData {
  std::vector<Obs> obs;
  std::map<int, int> fold_of_tag;
};

Eigen::MatrixXd Inputs(const std::vector<const Obs*>& rows) {
  Eigen::MatrixXd x(static_cast<Eigen::Index>(rows.size()), 3);
  for (size_t i = 0; i < rows.size(); ++i)
    x.row(static_cast<Eigen::Index>(i)) << rows[i]->board_x, rows[i]->board_y, rows[i]->level;
  return x;
}

Eigen::MatrixXd Outputs(const std::vector<const Obs*>& rows, int axis) {
  Eigen::MatrixXd z(static_cast<Eigen::Index>(rows.size()), 1);
  for (size_t i = 0; i < rows.size(); ++i)
    z(static_cast<Eigen::Index>(i), 0) = axis == 0 ? rows[i]->pixel_x : rows[i]->pixel_y;
  return z;
}

// Where a scored point's error goes: the fit's (full fit), the held-out points inside the
// training corners' hull, or those outside it.
struct Routing {
  bool full = false;
  std::set<const Obs*> outside;
  Errors* Of(Accumulator& a, const Obs* o) const {
    return full ? &a.fit : outside.count(o) ? &a.outside : &a.held;
  }
};

// Adds the distance of each observation in `rows` from its prediction to its errors.
template <class Predict>
void Score(const std::vector<const Obs*>& rows, const Predict& predict, const Routing& routing,
           Accumulator& a) {
  for (const Obs* o : rows) {
    const Eigen::Vector2d p = predict(*o);
    routing.Of(a, o)->Add(std::hypot(p.x() - o->pixel_x, p.y() - o->pixel_y));
  }
}

// The held-out observations outside the convex hull of the training corners' board points
// (scoring there is extrapolation).
std::set<const Obs*> OutsideHull(const std::vector<const Obs*>& train,
                                 const std::vector<const Obs*>& held) {
  std::vector<cv::Point2f> points;
  double scale = 0;
  for (const Obs* o : train) {
    points.emplace_back(static_cast<float>(o->board_x), static_cast<float>(o->board_y));
    scale = std::max({scale, std::abs(o->board_x), std::abs(o->board_y)});
  }
  std::set<const Obs*> out;
  if (points.size() < 3) {
    out.insert(held.begin(), held.end());
    return out;
  }
  std::vector<cv::Point2f> contour;
  cv::convexHull(points, contour);
  for (const Obs* o : held) {
    // Signed distance, positive inside; on the hull's edge (within rounding) counts as inside.
    const double d = cv::pointPolygonTest(
        contour, cv::Point2f(static_cast<float>(o->board_x), static_cast<float>(o->board_y)), true);
    if (d < -1e-5 * std::max(scale, 1e-12)) out.insert(o);
  }
  return out;
}

// The Cauchy loss's scale: MAD σ of the residuals, 1 without any, never 0.
double RobustSigma(const Eigen::VectorXd& residuals) {
  if (residuals.size() == 0) return 1.0;
  const double s =
      MadSigma(std::vector<double>(residuals.data(), residuals.data() + residuals.size()));
  return s > 0 ? s : 1e-6;
}

// The rows of the geometry table, in the order they were first named.
class GeometryRows {
 public:
  Accumulator& operator()(const std::string& method) {
    if (!acc_.count(method)) {
      order_.push_back(method);
      acc_[method].row.method = method;
      acc_[method].row.kind = "geometry";
      acc_[method].row.unit = "px";
    }
    return acc_[method];
  }
  void AppendTo(Comparison* out) {
    for (const std::string& m : order_) out->rows.push_back(acc_[m].Finish());
  }

 private:
  std::map<std::string, Accumulator> acc_;
  std::vector<std::string> order_;
};

// One fold of the geometry comparison: the held-out tags, the training points, the scored
// points (the training points at the full fit, fold −1; the held-out ones otherwise) and where
// each scored error goes.
struct GeometryFold {
  bool full = false;
  std::set<int> held_tags;
  std::vector<const Obs*> train, scored;
  Routing routing;
};

GeometryFold SplitFold(const GeometryData& data, int fold) {
  GeometryFold f;
  f.full = fold < 0;
  for (const auto& [tag, k] : data.fold_of_tag) {
    if (k == fold) f.held_tags.insert(tag);
  }
  std::vector<const Obs*> held;
  for (const Obs& o : data.obs) (f.held_tags.count(o.tag) ? held : f.train).push_back(&o);
  f.routing.full = f.full;
  if (!f.full) f.routing.outside = OutsideHull(f.train, held);
  f.scored = f.full ? f.train : held;
  return f;
}

// The corners' board points and pixels as the polynomial fits take them.
struct TrainingData {
  Eigen::MatrixXd x, zx, zy;
  explicit TrainingData(const std::vector<const Obs*>& train)
      : x(Inputs(train)), zx(Outputs(train, 0)), zy(Outputs(train, 1)) {}
};

// orthocal's plane fit, plain and with outlier rejection; returns the plain fit, whose
// polynomial Ceres then fits.
std::optional<plane::Calibration> ScoreOrthocal(const detect::ManifestDetection& detections,
                                                const CompareOptions& options,
                                                const GeometryFold& f, const TrainingData& t,
                                                GeometryRows& rows) {
  const detect::ManifestDetection training = WithoutTags(detections, f.held_tags);
  std::optional<plane::Calibration> plain;
  for (const bool rejecting : {false, true}) {
    Accumulator& a = rows(rejecting ? "orthocal-rejecting" : "orthocal");
    plane::CalibrationOptions o;
    o.geometry_only = true;
    o.forward_degrees = options.degrees;
    o.outlier_sigma = rejecting ? options.outlier_sigma : 0.0;
    try {
      const auto t0 = Clock::now();
      plane::Calibration cal = plane::Calibrate(training, o);
      const double search = MsSince(t0);
      const PolynomialMap& mx = cal.forward[0].fit.map();
      const PolynomialMap& my = cal.forward[1].fit.map();
      Score(
          f.scored,
          [&](const Obs& q) {
            const Eigen::Vector3d v(q.board_x, q.board_y, q.level);
            return Eigen::Vector2d(mx.Evaluate(v)[0], my.Evaluate(v)[0]);
          },
          f.routing, a);
      if (f.full) {
        a.row.params = Terms(cal.forward[0]) + Terms(cal.forward[1]);
        a.row.note =
            "degrees " + plane::DegreesLabel(cal.forward[0].degrees, cal.forward[0].board_total) +
            " / " + plane::DegreesLabel(cal.forward[1].degrees, cal.forward[1].board_total);
        if (rejecting) {
          a.row.fit_ms = search;
          a.row.note += ", " + std::to_string(cal.outliers.size()) +
                        " outliers excluded (fit_ms includes the degree search)";
        } else {
          // The solve at the chosen degrees alone, as Ceres is timed.
          const auto t1 = Clock::now();
          const PolynomialFit fx =
              PolynomialFit::Fit(cal.forward[0].fit.map().exponents(), t.x, t.zx);
          const PolynomialFit fy =
              PolynomialFit::Fit(cal.forward[1].fit.map().exponents(), t.x, t.zy);
          a.row.fit_ms = MsSince(t1);
          (void)fx, (void)fy;
          a.row.search_ms = search;
        }
      }
      if (!rejecting) plain = std::move(cal);
    } catch (const Error& e) {  // the method failed on this fold: a row, not the end
      a.Fail(e.what());
    }
  }
  return plain;
}

// Ceres's least squares of orthocal's polynomial, plain and with a Cauchy loss.
void ScoreCeres(const std::optional<plane::Calibration>& plain, const GeometryFold& f,
                const TrainingData& t, GeometryRows& rows) {
  for (const bool robust : {false, true}) {
    Accumulator& a = rows(robust ? "ceres-cauchy" : "ceres");
    if (!plain) {
      a.Fail("no orthocal fit to take the polynomial from");
      continue;
    }
    try {
      std::array<PolynomialMap, 2> maps;
      double ms = 0;
      std::string scales;
      for (int axis = 0; axis < 2; ++axis) {
        const PolynomialFit& reference = plain->forward[static_cast<size_t>(axis)].fit;
        CeresFitOptions co;
        if (robust) {
          co.loss = RobustLoss::kCauchy;
          co.loss_scale = 2.385 * RobustSigma(reference.residuals().col(0));
          scales += (axis ? ", " : "") + Fixed(co.loss_scale, 4);
        }
        const auto t0 = Clock::now();
        const CeresFitResult r = FitWithCeres(reference.basis(), t.x, axis == 0 ? t.zx : t.zy, co);
        ms += MsSince(t0);
        maps[static_cast<size_t>(axis)] = PolynomialMap(
            reference.basis().exponents(), reference.basis().scaling(), r.coefficients);
      }
      Score(
          f.scored,
          [&](const Obs& q) {
            const Eigen::Vector3d v(q.board_x, q.board_y, q.level);
            return Eigen::Vector2d(maps[0].Evaluate(v)[0], maps[1].Evaluate(v)[0]);
          },
          f.routing, a);
      if (f.full) {
        a.row.fit_ms = ms;
        a.row.params = Terms(plain->forward[0]) + Terms(plain->forward[1]);
        a.row.note = "orthocal's exponents and scaling";
        if (robust) a.row.note += ", Cauchy loss scale " + scales + " px";
      }
    } catch (const Error& e) {  // the method failed on this fold: a row, not the end
      a.Fail(e.what());
    }
  }
}

// The training corners as OpenCV's views: one (single pose) or one per capture; views with too
// few corners are left out (their held-out points then have no pose). `view_of_capture` maps a
// capture (0 for a single pose) to its view.
std::vector<View> OpenCvViews(const std::vector<const Obs*>& train, bool single,
                              std::map<int, int>* view_of_capture) {
  std::map<int, int> index_of_capture;
  std::vector<View> views;
  for (const Obs* o : train) {
    const int key = single ? 0 : o->capture;
    if (!index_of_capture.count(key)) {
      index_of_capture[key] = static_cast<int>(views.size());
      views.emplace_back();
    }
    View& v = views[static_cast<size_t>(index_of_capture[key])];
    v.board.emplace_back(o->board_x, o->board_y);
    v.pixel.emplace_back(o->pixel_x, o->pixel_y);
  }
  std::vector<View> usable;
  for (const auto& [capture, index] : index_of_capture) {
    if (views[static_cast<size_t>(index)].board.size() >= 6) {
      (*view_of_capture)[capture] = static_cast<int>(usable.size());
      usable.push_back(views[static_cast<size_t>(index)]);
    }
  }
  return usable;
}

// OpenCV's calibration with each classical model.
void ScoreOpenCv(bool single, const GeometryFold& f, const Comparison& out, GeometryRows& rows) {
  std::map<int, int> view_of_capture;
  const std::vector<View> usable = OpenCvViews(f.train, single, &view_of_capture);
  for (model::ClassicalModel m : AllCameraModels()) {
    Accumulator& a = rows(model::ClassicalModelName(m));
    try {
      if (usable.empty())
        throw InputError(model::ClassicalModelName(m) + ": no view with enough corners");
      const auto t0 = Clock::now();
      const CameraFit fit = FitCamera(m, usable, out.width, out.height);
      const double ms = MsSince(t0);
      std::map<int, std::vector<const Obs*>> per_view;
      for (const Obs* o : f.scored) {
        const auto it = view_of_capture.find(single ? 0 : o->capture);
        if (it != view_of_capture.end()) per_view[it->second].push_back(o);
      }
      for (const auto& [view, scored] : per_view) {
        std::vector<Eigen::Vector2d> board;
        for (const Obs* o : scored) board.emplace_back(o->board_x, o->board_y);
        const std::vector<Eigen::Vector2d> p = Project(fit, view, board);
        for (size_t i = 0; i < scored.size(); ++i)
          f.routing.Of(a, scored[i])
              ->Add(std::hypot(p[i].x() - scored[i]->pixel_x, p[i].y() - scored[i]->pixel_y));
      }
      if (f.full) {
        a.row.fit_ms = ms;
        a.row.params = fit.params;
        a.row.intrinsics = std::array<double, 4>{fit.fx, fit.fy, fit.cx, fit.cy};
        a.row.dist = fit.dist;
        a.row.note = fit.flags + "; OpenCV's RMS " + Fixed(fit.rms, 4) + " px over " +
                     std::to_string(usable.size()) + " view(s)";
      }
    } catch (const Error& e) {  // the method failed on this fold: a row, not the end
      a.Fail(e.what());
    }
  }
}

void CompareGeometry(const detect::ManifestDetection& detections, const CompareOptions& options,
                     const GeometryData& data, Comparison* out,
                     const std::function<void(const std::string&)>& say) {
  const int k = options.folds;
  GeometryRows rows;
  const bool single = !detections.multi_pose;
  std::vector<std::string> methods;
  if (single) methods = {"orthocal", "orthocal-rejecting", "ceres", "ceres-cauchy"};
  for (model::ClassicalModel m : AllCameraModels()) methods.push_back(model::ClassicalModelName(m));
  for (const std::string& m : methods) rows(m);

  for (int fold = -1; fold < k; ++fold) {
    say(fold < 0 ? "geometry: fitting every method to every corner"
                 : "geometry: fold " + std::to_string(fold + 1) + " of " + std::to_string(k));
    const GeometryFold f = SplitFold(data, fold);
    if (single) {
      const TrainingData t(f.train);
      ScoreCeres(ScoreOrthocal(detections, options, f, t, rows), f, t, rows);
    }
    ScoreOpenCv(single, f, *out, rows);
  }
  rows.AppendTo(out);
}

}  // namespace

Comparison Compare(const detect::CaptureManifest& manifest,
                   const detect::ManifestDetection& detections, const CompareOptions& options,
                   const std::function<void(const std::string&)>& progress) {
  auto say = [&](const std::string& m) {
    if (progress) progress(m);
  };
  Comparison out;
  out.manifest = detections.manifest;
  out.folds = options.folds;
  out.multi_pose = detections.multi_pose;
  out.captures = static_cast<int>(detections.captures.size());
  if (!detections.captures.empty()) {
    out.width = detections.captures.front().width;
    out.height = detections.captures.front().height;
  }
  GeometryData data;
  data.obs = detect::CornerObservations(detections);
  if (data.obs.empty()) {
    throw InputError(
        detections.manifest +
        ": no corners were detected in any capture; check the target spec and the images");
  }
  std::set<int> tags;
  for (const Obs& o : data.obs) tags.insert(o.tag);
  out.tags = static_cast<int>(tags.size());
  out.observations = static_cast<int>(data.obs.size());
  if (detect::IsRig(detections)) {
    // A rig: folded by moment, each camera's pose carried into the others.
    if (options.geometry) CompareRig(detections, options, &out, say);
    if (options.photometry)
      out.notes.push_back("photometry: skipped, a rig's photometry is each camera's own");
    out.multi_pose = true;
    return out;
  }
  if (detections.multi_pose) {
    // Many views: the camera models, folded by view; no brightness lattice.
    if (options.geometry) CompareViews(detections, options, &out, say);
    if (options.photometry)
      out.notes.push_back("photometry: skipped, a multi-pose set has no brightness lattice");
    return out;
  }
  if (options.folds < 2 || options.folds > out.tags) {
    throw InputError("folds " + std::to_string(options.folds) + ": give 2 to " +
                     std::to_string(out.tags) + " (the number of " +
                     (detections.target.is_checkered() ? "corners" : "tags") + " detected)");
  }
  int rank = 0;
  for (int tag : tags) data.fold_of_tag[tag] = rank++ % options.folds;
  if (options.geometry) CompareGeometry(detections, options, data, &out, say);
  if (options.photometry) ComparePhotometry(manifest, detections, options, data.obs, &out, say);
  return out;
}

}  // namespace orthocal::compare
