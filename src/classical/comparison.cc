#include "orthocal/classical/comparison.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <set>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "orthocal/camera/opencv_camera.h"
#include "orthocal/classical/response_curve.h"
#include "orthocal/core/error.h"
#include "orthocal/core/robust_statistics.h"
#include "orthocal/crosscheck/ceres_polynomial_fit.h"
#include "orthocal/detect/corner_observations.h"
#include "orthocal/io/image_io.h"
#include "scoring.h"
#include "view_comparison.h"

namespace orthocal::classical {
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

detect::ManifestDetection WithoutLevel(const detect::ManifestDetection& d, double level) {
  detect::ManifestDetection out = d;
  out.captures.clear();
  for (const detect::CaptureDetection& c : d.captures) {
    if (c.level != level) out.captures.push_back(c);
  }
  return out;
}

int Terms(const plane::FittedComponent& c) {
  return static_cast<int>(c.fit.orthonormal_coefficients().rows());
}

std::string Pad(const std::string& s, size_t width) {
  return s.size() >= width ? s : std::string(width - s.size(), ' ') + s;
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

void CompareGeometry(const detect::ManifestDetection& detections, const CompareOptions& options,
                     const GeometryData& data, Comparison* out,
                     const std::function<void(const std::string&)>& say) {
  const int k = options.folds;
  std::map<std::string, Accumulator> acc;
  std::vector<std::string> order;
  auto row = [&](const std::string& method) -> Accumulator& {
    if (!acc.count(method)) {
      order.push_back(method);
      acc[method].row.method = method;
      acc[method].row.kind = "geometry";
      acc[method].row.unit = "px";
    }
    return acc[method];
  };
  const bool single = !detections.multi_pose;
  std::vector<std::string> methods;
  if (single) methods = {"orthocal", "orthocal-rejecting", "ceres", "ceres-cauchy"};
  for (model::ClassicalModel m : AllCameraModels()) methods.push_back(model::ClassicalModelName(m));
  for (const std::string& m : methods) row(m);

  for (int fold = -1; fold < k; ++fold) {
    say(fold < 0 ? "geometry: fitting every method to every corner"
                 : "geometry: fold " + std::to_string(fold + 1) + " of " + std::to_string(k));
    std::set<int> held_tags;
    for (const auto& [tag, f] : data.fold_of_tag) {
      if (f == fold) held_tags.insert(tag);
    }
    std::vector<const Obs*> train, held;
    for (const Obs& o : data.obs) (held_tags.count(o.tag) ? held : train).push_back(&o);
    const bool full = fold < 0;
    // Full fit: the training points are scored (fit RMS); fold: the held-out ones.
    Routing routing;
    routing.full = full;
    if (!full) routing.outside = OutsideHull(train, held);
    const std::vector<const Obs*>& scored = full ? train : held;

    if (single) {
      const detect::ManifestDetection training = WithoutTags(detections, held_tags);
      const Eigen::MatrixXd x = Inputs(train);
      const Eigen::MatrixXd zx = Outputs(train, 0), zy = Outputs(train, 1);
      std::optional<plane::Calibration> plain;
      for (const bool rejecting : {false, true}) {
        Accumulator& a = row(rejecting ? "orthocal-rejecting" : "orthocal");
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
              scored,
              [&](const Obs& q) {
                const Eigen::Vector3d v(q.board_x, q.board_y, q.level);
                return Eigen::Vector2d(mx.Evaluate(v)[0], my.Evaluate(v)[0]);
              },
              routing, a);
          if (full) {
            a.row.params = Terms(cal.forward[0]) + Terms(cal.forward[1]);
            a.row.note = "degrees " +
                         plane::DegreesLabel(cal.forward[0].degrees, cal.forward[0].board_total) +
                         " / " +
                         plane::DegreesLabel(cal.forward[1].degrees, cal.forward[1].board_total);
            if (rejecting) {
              a.row.fit_ms = search;
              a.row.note += ", " + std::to_string(cal.outliers.size()) +
                            " outliers excluded (fit_ms includes the degree search)";
            } else {
              // The solve at the chosen degrees alone, as Ceres is timed.
              const auto t1 = Clock::now();
              const PolynomialFit fx =
                  PolynomialFit::Fit(cal.forward[0].fit.map().exponents(), x, zx);
              const PolynomialFit fy =
                  PolynomialFit::Fit(cal.forward[1].fit.map().exponents(), x, zy);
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
      for (const bool robust : {false, true}) {
        Accumulator& a = row(robust ? "ceres-cauchy" : "ceres");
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
            const CeresFitResult r = FitWithCeres(reference.basis(), x, axis == 0 ? zx : zy, co);
            ms += MsSince(t0);
            maps[static_cast<size_t>(axis)] = PolynomialMap(
                reference.basis().exponents(), reference.basis().scaling(), r.coefficients);
          }
          Score(
              scored,
              [&](const Obs& q) {
                const Eigen::Vector3d v(q.board_x, q.board_y, q.level);
                return Eigen::Vector2d(maps[0].Evaluate(v)[0], maps[1].Evaluate(v)[0]);
              },
              routing, a);
          if (full) {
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

    // OpenCV: one view (single pose) or one per capture.
    std::map<int, int> view_of_capture;
    std::vector<View> views;
    for (const Obs* o : train) {
      const int key = single ? 0 : o->capture;
      if (!view_of_capture.count(key)) {
        view_of_capture[key] = static_cast<int>(views.size());
        views.emplace_back();
      }
      View& v = views[static_cast<size_t>(view_of_capture[key])];
      v.board.emplace_back(o->board_x, o->board_y);
      v.pixel.emplace_back(o->pixel_x, o->pixel_y);
    }
    // Views with too few corners are left out (their held-out points then have no pose).
    std::vector<View> usable;
    std::map<int, int> usable_of_capture;
    for (const auto& [capture, index] : view_of_capture) {
      if (views[static_cast<size_t>(index)].board.size() >= 6) {
        usable_of_capture[capture] = static_cast<int>(usable.size());
        usable.push_back(views[static_cast<size_t>(index)]);
      }
    }
    for (model::ClassicalModel m : AllCameraModels()) {
      Accumulator& a = row(model::ClassicalModelName(m));
      try {
        if (usable.empty())
          throw InputError(model::ClassicalModelName(m) + ": no view with enough corners");
        const auto t0 = Clock::now();
        const CameraFit fit = FitCamera(m, usable, out->width, out->height);
        const double ms = MsSince(t0);
        std::map<int, std::vector<const Obs*>> per_view;
        for (const Obs* o : scored) {
          const auto it = usable_of_capture.find(single ? 0 : o->capture);
          if (it != usable_of_capture.end()) per_view[it->second].push_back(o);
        }
        for (const auto& [view, rows] : per_view) {
          std::vector<Eigen::Vector2d> board;
          for (const Obs* o : rows) board.emplace_back(o->board_x, o->board_y);
          const std::vector<Eigen::Vector2d> p = Project(fit, view, board);
          for (size_t i = 0; i < rows.size(); ++i)
            routing.Of(a, rows[i])
                ->Add(std::hypot(p[i].x() - rows[i]->pixel_x, p[i].y() - rows[i]->pixel_y));
        }
        if (full) {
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
  for (const std::string& m : order) out->rows.push_back(acc[m].Finish());
}

// ---------------------------------------------------------------------------------------------
// Photometry.

// Per board corner (tag · 4 + corner) and capture level: the mean flat intensity there.
using LevelSamples = std::map<double, std::map<int, double>>;

LevelSamples MeanIntensities(const std::vector<Obs>& obs) {
  std::map<double, std::map<int, std::pair<double, int>>> sums;
  for (const Obs& o : obs) {
    if (!o.intensity) continue;
    auto& s = sums[o.level][o.tag * 4 + o.corner];
    s.first += *o.intensity;
    ++s.second;
  }
  LevelSamples out;
  for (const auto& [level, m] : sums) {
    for (const auto& [key, s] : m) out[level][key] = s.first / s.second;
  }
  return out;
}

// The capture level nearest `level` among `levels` (ties: the higher).
double Nearest(const std::set<double>& levels, double level) {
  double best = *levels.begin();
  for (double l : levels) {
    if (std::abs(l - level) <= std::abs(best - level)) best = l;
  }
  return best;
}

void ComparePhotometry(const detect::CaptureManifest& manifest,
                       const detect::ManifestDetection& detections, const CompareOptions& options,
                       const std::vector<Obs>& obs, Comparison* out,
                       const std::function<void(const std::string&)>& say) {
  if (detections.multi_pose) {
    out->notes.push_back("photometry: skipped, a multi-pose set has no brightness lattice");
    return;
  }
  bool all_flat = !detections.captures.empty();
  std::set<double> capture_levels;
  for (const detect::CaptureDetection& c : detections.captures) {
    all_flat = all_flat && c.intensity_source == "flat";
    capture_levels.insert(c.level);
  }
  std::set<double> flat_levels;
  for (const detect::ManifestImage& f : manifest.flats) flat_levels.insert(f.level);
  if (!all_flat || capture_levels.size() < 2) {
    out->notes.push_back(
        "photometry: skipped, it needs a flat at every capture level and at least two levels "
        "(three with the dark frame)");
    return;
  }
  for (double l : capture_levels) {
    if (l > *flat_levels.begin() && l < *flat_levels.rbegin()) out->heldout_levels.push_back(l);
  }
  if (out->heldout_levels.empty()) {
    out->notes.push_back(
        "photometry: skipped, no capture level lies strictly inside the flats' levels (add a dark "
        "frame or a third level)");
    return;
  }
  const bool with_dark = manifest.FlatAt(0.0) != nullptr;
  const LevelSamples means = MeanIntensities(obs);
  const double full_scale = detections.captures.front().bit_depth == 16 ? 65535.0 : 255.0;
  // The response curves' exposure stack: the first capture of each level (the board's black and
  // white give every level a wide range of values; a flat's values span only its vignetting, and
  // stacks of flats leave the curve between them undetermined).
  std::map<double, std::string> stack_paths;
  for (const detect::ManifestImage& m : manifest.captures) {
    if (m.level > 0 && !stack_paths.count(m.level)) stack_paths[m.level] = m.path;
  }
  std::map<double, cv::Mat>
      stack;  // read when first needed; an unreadable one fails those rows only
  const int flat_count =
      static_cast<int>(std::count_if(manifest.flats.begin(), manifest.flats.end(),
                                     [](const detect::ManifestImage& f) { return f.level > 0; }));
  const double pixels = static_cast<double>(out->width) * out->height;

  Accumulator orthocal, flat_field;
  orthocal.row.method = "orthocal";
  flat_field.row.method = "flat-field";
  std::map<ResponseMethod, Accumulator> response;
  for (ResponseMethod m : {ResponseMethod::kDebevec, ResponseMethod::kRobertson})
    response[m].row.method = ResponseName(m);

  // fold: the held-out level, or −1 for the fit to every level.
  std::vector<double> folds = {-1.0};
  folds.insert(folds.end(), out->heldout_levels.begin(), out->heldout_levels.end());
  for (const double held_level : folds) {
    const bool full = held_level < 0;
    say(full ? "photometry: fitting every method to every level"
             : "photometry: holding out level " + Fixed(held_level, 4));
    std::set<double> train_levels;
    for (double l : capture_levels) {
      if (l != held_level) train_levels.insert(l);
    }
    // Scored points: the held-out level's, or (full fit) every level's.
    std::vector<const Obs*> scored;
    for (const Obs& o : obs) {
      if (o.intensity && (full ? o.level > 0 : o.level == held_level)) scored.push_back(&o);
    }
    auto target = [&](Accumulator& a) { return full ? &a.fit : &a.held; };
    auto relative = [](double estimate, double level) {
      return 100.0 * (estimate - level) / level;
    };

    // orthocal: calibrate on the remaining levels, then the level inverse.
    try {
      const auto t0 = Clock::now();
      plane::CalibrationOptions o;
      o.forward_degrees = options.degrees;
      const plane::Calibration cal =
          plane::Calibrate(full ? detections : WithoutLevel(detections, held_level), o);
      const double ms = MsSince(t0);
      const plane::FittedComponent* level = cal.Inverse("level");
      const plane::FittedComponent* intensity = cal.Forward("intensity");
      if (!level || !intensity)
        throw InputError("the calibration has no level inverse with these levels");
      const PolynomialMap& map = level->fit.map();
      for (const Obs* q : scored)
        target(orthocal)->Add(relative(
            map.Evaluate(Eigen::Vector3d(q->pixel_x, q->pixel_y, *q->intensity))[0], q->level));
      if (full) {
        orthocal.row.fit_ms = ms;
        orthocal.row.params = Terms(*intensity) + Terms(*level);
        orthocal.row.note =
            "intensity " + plane::DegreesLabel(intensity->degrees, intensity->board_total) +
            ", level inverse " + plane::DegreesLabel(level->degrees, level->board_total) +
            (cal.dark_used ? ", dark frame used" : "") + " (fit_ms: the whole calibration)";
      }
    } catch (const Error& e) {  // the method failed on this fold: a row, not the end
      orthocal.Fail(e.what());
    }

    // Flat-field division and the response curves, with the nearest remaining flat as the gain.
    // At the fit to every level, every point's own flat is the nearest: 0 by construction.
    std::map<ResponseMethod, ResponseCurve> curves;
    std::map<ResponseMethod, double> curve_ms;
    for (auto& [m, a] : response) {
      try {
        std::vector<cv::Mat> images;
        std::vector<double> times;
        for (double l : train_levels) {
          if (!stack_paths.count(l)) continue;
          if (!stack.count(l)) stack[l] = io::ReadGrayImage(stack_paths.at(l));
          images.push_back(stack.at(l));
          times.push_back(l);
        }
        const auto t1 = Clock::now();
        curves[m] = FitResponse(m, images, times);
        curve_ms[m] = MsSince(t1);
      } catch (const Error& e) {  // the method failed on this fold: a row, not the end
        a.Fail(e.what());
      }
    }
    for (const Obs* q : scored) {
      const double reference = Nearest(train_levels, q->level);
      const auto& at = means.at(reference);
      const auto it = at.find(q->tag * 4 + q->corner);
      if (it == at.end()) continue;
      const double f = it->second, d = with_dark && q->dark ? *q->dark : 0.0;
      if (f - d > 0)
        target(flat_field)->Add(relative(reference * (*q->intensity - d) / (f - d), q->level));
      for (auto& [m, curve] : curves) {
        const double scale = 255.0 / full_scale;
        const double r = curve.Evaluate(f * scale);
        if (r > 0)
          target(response[m])
              ->Add(relative(reference * curve.Evaluate(*q->intensity * scale) / r, q->level));
      }
    }
    if (full) {
      const int flats = flat_count + (with_dark ? 1 : 0);
      flat_field.row.params = static_cast<int>(pixels) * flats;
      flat_field.row.fit_ms = 0.0;
      flat_field.row.note = std::string("nearest flat") +
                            (with_dark ? ", dark frame subtracted" : "") +
                            "; params: one per pixel per flat";
      for (auto& [m, a] : response) {
        a.row.params = 256 + static_cast<int>(pixels) * flat_count;
        a.row.fit_ms = curve_ms.count(m) ? curve_ms[m] : 0.0;
        a.row.note =
            "response from one capture per level (levels as exposure times), nearest flat as the "
            "gain map";
      }
    }
  }
  for (Accumulator* a : {&orthocal, &flat_field, &response[ResponseMethod::kDebevec],
                         &response[ResponseMethod::kRobertson]}) {
    a->row.kind = "photometry";
    a->row.unit = "%";
    out->rows.push_back(a->Finish());
  }
}

}  // namespace

const ComparisonRow* Comparison::Row(const std::string& method) const {
  for (const ComparisonRow& r : rows) {
    if (r.method == method) return &r;
  }
  return nullptr;
}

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
                     (detections.target.is_chessboard() ? "corners" : "tags") + " detected)");
  }
  int rank = 0;
  for (int tag : tags) data.fold_of_tag[tag] = rank++ % options.folds;
  if (options.geometry) CompareGeometry(detections, options, data, &out, say);
  if (options.photometry) ComparePhotometry(manifest, detections, options, data.obs, &out, say);
  return out;
}

std::string ToJson(const Comparison& c) {
  using Json = nlohmann::ordered_json;
  auto figure = [](const ComparisonRow& r, double v) {
    return r.error.empty() && std::isfinite(v) ? Json(v) : Json(nullptr);
  };
  Json rows = Json::array();
  for (const ComparisonRow& r : c.rows) {
    Json j = {{"method", r.method},
              {"kind", r.kind},
              {"unit", r.unit},
              {"params", r.params},
              {"fit_rms", figure(r, r.fit_rms)},
              {"heldout_rms", figure(r, r.heldout_points ? r.heldout_rms : NAN)},
              {"heldout_max", figure(r, r.heldout_points ? r.heldout_max : NAN)},
              {"fit_ms", figure(r, r.fit_ms)},
              {"fit_points", r.fit_points},
              {"heldout_points", r.heldout_points}};
    if (r.kind == "geometry") {
      j["outside_rms"] = figure(r, r.outside_points ? r.outside_rms : NAN);
      j["outside_max"] = figure(r, r.outside_points ? r.outside_max : NAN);
      j["outside_points"] = r.outside_points;
    }
    if (r.search_ms) j["search_ms"] = *r.search_ms;
    if (r.intrinsics && r.error.empty()) {
      j["intrinsics"] = {{"fx", (*r.intrinsics)[0]},
                         {"fy", (*r.intrinsics)[1]},
                         {"cx", (*r.intrinsics)[2]},
                         {"cy", (*r.intrinsics)[3]}};
      j["dist"] = r.dist;
    }
    if (!r.note.empty()) j["note"] = r.note;
    if (!r.error.empty()) j["error"] = r.error;
    rows.push_back(j);
  }
  Json j = {{"format", "orthocal-comparison"},
            {"version", 1},
            {"manifest", c.manifest},
            {"poses", c.multi_pose ? "multi" : "single"},
            {"width", c.width},
            {"height", c.height},
            {"captures", c.captures},
            {"tags", c.tags},
            {"views", c.views},
            {"observations", c.observations},
            {"folds", c.folds},
            {"heldout_levels", c.heldout_levels},
            {"geometry_unit", "px: Euclidean distance from the observed corner"},
            {"photometry_unit", "%: 100·(recovered level − true level)/true level"},
            {"rows", rows},
            {"notes", c.notes}};
  return j.dump(1) + "\n";
}

std::string ToText(const Comparison& c) {
  std::string s = c.manifest + ": " + std::to_string(c.captures) + " capture(s), " +
                  std::to_string(c.tags) + " tags or corners, " + std::to_string(c.observations) +
                  " corner observations, " +
                  (c.multi_pose ? std::to_string(c.views) + " views" : "one pose") + "\n";
  auto table = [&](const std::string& kind, const std::string& title) {
    bool any = false;
    for (const ComparisonRow& r : c.rows) any = any || r.kind == kind;
    if (!any) return;
    const bool geometry = kind == "geometry";
    char line[256];
    std::snprintf(line, sizeof line, "\n%s\n  %-20s %8s %9s %12s %12s %s%9s\n", title.c_str(),
                  "method", "params", "fit RMS", "held-out RMS", "held-out max",
                  geometry ? " outside RMS" : "", "fit ms");
    s += line;
    for (const ComparisonRow& r : c.rows) {
      if (r.kind != kind) continue;
      if (!r.error.empty()) {
        std::snprintf(line, sizeof line, "  %-20s failed: ", r.method.c_str());
        s += line + r.error + "\n";
        continue;
      }
      const int digits = geometry ? 4 : 3;
      const std::string outside = !geometry          ? ""
                                  : r.outside_points ? " " + Pad(Fixed(r.outside_rms, digits), 11)
                                                     : " " + Pad("-", 11);
      const std::string held = r.heldout_points ? Fixed(r.heldout_rms, digits) : "-";
      const std::string held_max = r.heldout_points ? Fixed(r.heldout_max, digits) : "-";
      std::snprintf(line, sizeof line, "  %-20s %8d %9s %12s %12s %s%9s\n", r.method.c_str(),
                    r.params, Fixed(r.fit_rms, digits).c_str(), held.c_str(), held_max.c_str(),
                    outside.c_str(), Fixed(r.fit_ms, 1).c_str());
      s += line;
    }
  };
  table("geometry", c.multi_pose ? "geometry, px (" + std::to_string(c.folds) +
                                       "-fold by view over " + std::to_string(c.views) +
                                       " views; a held-out view's pose from half its corners, "
                                       "scored on the other half, and back)"
                                 : "geometry, px (" + std::to_string(c.folds) +
                                       "-fold by tag; held-out: corners inside the training "
                                       "corners' hull; outside: beyond it)");
  std::string levels;
  for (double l : c.heldout_levels) levels += (levels.empty() ? "" : ", ") + Fixed(l, 3);
  table("photometry", "photometry, % of the true level (leave-one-level-out over " + levels + ")");
  // The best held-out figure per kind, against the others.
  for (const std::string kind : {"geometry", "photometry"}) {
    const ComparisonRow* best = nullptr;
    for (const ComparisonRow& r : c.rows) {
      if (r.kind == kind && r.error.empty() && r.heldout_points > 0 &&
          (!best || r.heldout_rms < best->heldout_rms * (1 - 1e-9))) {
        best = &r;
      }
    }
    if (best)
      s += "\nbest held-out " + kind + ": " + best->method + " (" + Fixed(best->heldout_rms, 4) +
           " " + best->unit + ")";
  }
  s += "\n";
  for (const std::string& n : c.notes) s += "note: " + n + "\n";
  return s;
}

}  // namespace orthocal::classical
