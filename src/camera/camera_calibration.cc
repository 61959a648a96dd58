#include "orthocal/camera/camera_calibration.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <map>
#include <set>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>

#include "alternation.h"
#include "camera_refit.h"
#include "camera_start.h"
#include "joint_crosscheck.h"
#include "lens_inverse.h"
#include "lens_outliers.h"
#include "lens_problem.h"
#include "lens_residuals.h"
#include "lens_uncertainty.h"
#include "orthocal/core/error.h"
#include "orthocal/detect/corner_observations.h"
#include "orthocal/target/target_spec.h"
#include "shape_search.h"

namespace orthocal::camera {
namespace {

using Clock = std::chrono::steady_clock;

double MsSince(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

void CheckOptions(const CameraCalibrationOptions& options) {
  if (!(options.q >= 0) || !std::isfinite(options.q))
    throw InputError("q must be a finite number ≥ 0 (the prior's weight in observations)");
  if (!(options.outlier_sigma >= 0) || !std::isfinite(options.outlier_sigma)) {
    throw InputError("outlier_sigma must be a finite number ≥ 0 (0 keeps every corner and view)");
  }
  if (options.degree && (*options.degree < 1 || *options.degree > 20))
    throw InputError("degree must be 1..20");
  if (options.level_degree && (*options.level_degree < 0 || *options.level_degree > 4))
    throw InputError("level degree must be 0..4");
  if (options.max_degree < 1 || options.max_degree > 20)
    throw InputError("max degree must be 1..20");
}

// The model's frame: its source, image size, target and levels (ascending). Throws InputError
// for no captures, or captures of different sizes.
model::CameraModel ModelFrame(const detect::ManifestDetection& detections, double q) {
  if (detections.captures.empty()) throw InputError(detections.manifest + ": no captures");
  model::CameraModel m;
  m.manifest = detections.manifest;
  m.source = detections.manifest;
  m.width = detections.captures.front().width;
  m.height = detections.captures.front().height;
  m.bit_depth = detections.captures.front().bit_depth;
  m.target_json = target::ToJson(detections.target);
  m.board_units = detections.target.units;
  m.q = q;
  for (const detect::CaptureDetection& c : detections.captures) {
    if (c.width != m.width || c.height != m.height) {
      throw InputError(c.image + ": " + std::to_string(c.width) + "x" + std::to_string(c.height) +
                       " but " + detections.captures.front().image + " is " +
                       std::to_string(m.width) + "x" + std::to_string(m.height) +
                       "; one calibration needs one camera and image size");
    }
    if (std::find(m.levels.begin(), m.levels.end(), c.level) == m.levels.end())
      m.levels.push_back(c.level);
  }
  std::sort(m.levels.begin(), m.levels.end());
  return m;
}

// The alternation, the outliers, and the core and degrees by view: a full search at the start's
// poses (OpenCV's are close to the truth; an unsuitable first model would bend them), converged,
// outliers in three rounds, then a search around the choice at its own poses and, when it moves,
// converged again with two more rounds of outliers.
void Estimate(LensEstimate* e, const CameraStart& start, bool search,
              const detect::ManifestDetection& detections, const CameraCalibrationOptions& options,
              std::vector<CameraDegreeTrial>* trials, const Progress& say) {
  if (search) {
    say("choosing the core and degree by cross-validation over views, at the start's poses");
    e->shape =
        ShapeSearch(e->views, e->gauge, options, start.max_level_degree, trials).Full(e->shape);
  }
  Converge(e, options, say);
  ExcludeOutliers(e, 3, detections, options, say);
  if (!search) return;
  say("checking the core and degree around the choice, at its poses");
  const LensShape next =
      ShapeSearch(e->views, e->gauge, options, start.max_level_degree, trials).Around(e->shape);
  if (next == e->shape) return;
  e->shape = next;
  Converge(e, options, say);
  ExcludeOutliers(e, 2, detections, options, say);
}

// Every trial once, at its latest poses, in order of core, level degree, degree and radial
// degree.
void KeepLatestTrials(std::vector<CameraDegreeTrial>* trials) {
  std::map<std::tuple<int, int, int, int>, CameraDegreeTrial> latest;
  for (const CameraDegreeTrial& t : *trials)
    latest[{static_cast<int>(t.core), t.level_degree, t.degree, t.radial}] = t;
  trials->clear();
  for (const auto& [key, t] : latest) trials->push_back(t);
}

// The forward and inverse components and their statistics; dof is the corners' degrees of
// freedom (both components' terms less the three gauge constraints, and 6 per view).
void StoreMaps(const LensFit& fit, const ScatteredFit& inverse, int inverse_degree, double view_cv,
               double dof, model::CameraModel* m) {
  const LensShape& shape = fit.shape;
  const std::vector<int> inverse_degrees = {inverse_degree, inverse_degree, shape.level_degree};
  m->forward = ForwardComponents(fit.fit.map, shape);
  m->lens_degree = shape.degree;
  m->lens_radial_degree = shape.radial;
  m->inverse = {Component(inverse.map, 0, "u1", "1", {"pixel_x", "pixel_y", "level"},
                          inverse_degrees, inverse_degree),
                Component(inverse.map, 1, "u2", "1", {"pixel_x", "pixel_y", "level"},
                          inverse_degrees, inverse_degree)};
  const int n = static_cast<int>(fit.rows.size());
  for (int c = 0; c < 2; ++c) {
    model::ComponentStats& s = m->forward[static_cast<size_t>(c)].stats;
    s.observations = n;
    s.rms = std::sqrt(fit.fit.residuals.col(c).squaredNorm() / n);
    s.max = fit.fit.residuals.col(c).cwiseAbs().maxCoeff();
    s.loo_rms = view_cv / std::sqrt(2.0);  // the view cross-validation, per component
    s.loo_max = std::numeric_limits<double>::quiet_NaN();  // not computed: null in calib.json
    if (dof > 0) s.noise_sigma = std::sqrt(fit.fit.residuals.squaredNorm() / dof);
    s.outliers_excluded = static_cast<int>(
        std::count_if(m->outliers.begin(), m->outliers.end(), [&](const model::Outlier& o) {
          return o.component == m->forward[static_cast<size_t>(c)].name;
        }));
    m->forward[static_cast<size_t>(c)].loo_rms = s.loo_rms;
    model::ComponentStats& si = m->inverse[static_cast<size_t>(c)].stats;
    si.observations = n;
    si.rms = std::sqrt(inverse.residuals.col(c).squaredNorm() / n);
    si.max = inverse.residuals.col(c).cwiseAbs().maxCoeff();
    si.loo_rms = si.loo_max =
        std::numeric_limits<double>::quiet_NaN();  // the inverse is not cross-validated
  }
}

// The views into the model: poses, residuals and hulls; an excluded view's pose is solved at the
// final model (into *views too), for its RMS.
void StoreViews(std::vector<BoardView>* views, const LensFit& fit, model::CameraModel* m) {
  const std::map<int, double> view_rms = ViewRms(fit);
  const Lens lens = fit.lens();
  for (size_t vi = 0; vi < views->size(); ++vi) {
    BoardView& v = (*views)[vi];
    model::CameraView cv_out;
    cv_out.id = v.id;
    cv_out.images = v.images;
    cv_out.excluded = v.excluded;
    cv_out.note = v.note;
    if (v.excluded && static_cast<int>(v.obs.size()) >= kMinViewCorners && SpansThePlane(v) &&
        !(v.pose.translation.z() == 0)) {
      BoardView all = v;
      for (Observation& o : all.obs) o.used = true;
      const ViewCorners corners = all.Used();
      v.pose = SolvePose(lens, corners, v.pose);
      std::vector<double> r(2 * static_cast<size_t>(corners.size()));
      double pose[6];
      PoseArray(v.pose, pose);
      ViewResiduals(lens, corners, pose, r.data(), nullptr, nullptr);
      cv_out.rms = std::sqrt(
          Eigen::Map<Eigen::VectorXd>(r.data(), static_cast<Eigen::Index>(r.size())).squaredNorm() /
          corners.size());
    }
    cv_out.camera_from_board = v.pose;
    if (!v.excluded) {
      cv_out.corners = v.used_count();
      cv_out.rms = view_rms.count(static_cast<int>(vi)) ? view_rms.at(static_cast<int>(vi)) : 0.0;
      std::vector<Eigen::Vector2d> pixels;
      for (const Observation& o : v.obs) {
        if (o.used) pixels.push_back(o.pixel);
      }
      cv_out.hull = model::ConvexHull(pixels);
    }
    m->views.push_back(cv_out);
  }
}

// The summary over the covered frame: coverage, and the inverse's round trip alone and with
// Newton.
void SummariseFrame(model::CameraModel* m) {
  model::CameraSummary& s = m->summary;
  const model::CoverageIndex coverage = model::CoverageIndex::OfViews(m->views);
  const std::vector<Eigen::Vector2d> grid = FrameGrid(m->width, m->height, 4.0);
  int covered = 0;
  for (const Eigen::Vector2d& p : grid) covered += coverage.Inside(p) ? 1 : 0;
  s.coverage = grid.empty() ? 0.0 : static_cast<double>(covered) / static_cast<double>(grid.size());
  double sum2 = 0, worst = 0, newton = 0;
  int count = 0;
  const double level = m->DefaultLevel();
  for (const Eigen::Vector2d& p :
       FrameGrid(m->width, m->height, std::max(2.0, std::min(m->width, m->height) / 120.0))) {
    if (!coverage.Inside(p)) continue;
    const double d = (m->Forward(m->InverseApprox(p, level), level) - p).norm();
    sum2 += d * d;
    worst = std::max(worst, d);
    const auto u = m->UnprojectToU(p, level);
    newton = std::max(
        newton, u ? (m->Forward(*u, level) - p).norm() : std::numeric_limits<double>::infinity());
    ++count;
  }
  s.round_trip_rms = count ? std::sqrt(sum2 / count) : 0.0;
  s.round_trip_max = worst;
  s.newton_max = newton;
}

// The summary's figures of the fit: iterations, RMS, σ̂, the view cross-validation, corners.
void SummariseFit(const LensEstimate& e, double view_cv, double dof, model::CameraModel* m) {
  model::CameraSummary& s = m->summary;
  s.iterations = static_cast<int>(e.history.size()) - 1;
  s.rms = e.fit.rms;
  if (dof > 0) s.noise_sigma = std::sqrt(e.fit.fit.residuals.squaredNorm() / dof);
  s.view_cv_rms = view_cv;
  s.observations = static_cast<int>(e.fit.rows.size());
  std::set<std::pair<int, int>> corners;
  for (const auto& [vi, k] : e.fit.rows)
    corners.insert({vi, e.views[static_cast<size_t>(vi)].obs[static_cast<size_t>(k)].key});
  s.corners = static_cast<int>(corners.size());
}

// Steps 5 and 6: P fitted at the estimate's poses, the inverse, the views, the uncertainty and
// the summary, into out->model (whose core, gauge, outliers and frame are set).
void FinishModel(LensEstimate* estimate, double q, const Progress& say, CameraCalibration* out) {
  LensEstimate& e = *estimate;
  model::CameraModel& m = out->model;
  const LensShape& shape = e.shape;
  e.fit = FitLens(e.views, shape, e.gauge, q, true);
  const LensFit& fit = e.fit;
  const double view_cv = ViewCrossValidation(e.views, fit, q);
  for (size_t r = 0; r < fit.rows.size(); ++r) {
    const auto [vi, k] = fit.rows[r];
    out->residuals.push_back({vi,
                              e.views[static_cast<size_t>(vi)].obs[static_cast<size_t>(k)].pixel,
                              fit.fit.residuals.row(static_cast<Eigen::Index>(r)).transpose()});
  }

  // 5. The inverse, and the model.
  say("fitting the inverse");
  const ScatteredFit inverse = FitInverse(fit, 12, &out->inverse_degree);
  const int n = static_cast<int>(fit.rows.size());
  const double dof = 2.0 * n - (2.0 * LensTerms(shape) - 3.0) - 6.0 * UsedViews(e.views);
  StoreMaps(fit, inverse, out->inverse_degree, view_cv, dof, &m);
  StoreViews(&e.views, fit, &m);

  // 6. The uncertainty, and the summary over the frame.
  if (dof > 0) {
    say("predicting the projection uncertainty");
    out->uncertainty =
        UncertaintyOf(e.views, fit, e.gauge, q, std::sqrt(fit.fit.residuals.squaredNorm() / dof));
  }
  SummariseFit(e, view_cv, dof, &m);
  SummariseFrame(&m);
  if (out->uncertainty) SummariseUncertainty(&*out->uncertainty, &m, &out->uncertainty_grid);
}

}  // namespace

Initialisation ParseInitialisation(const std::string& text, const std::string& field) {
  if (text == "auto" || text == "radial") return Initialisation::kAuto;
  if (text == "opencv") return Initialisation::kOpenCv;
  if (text == "rational") return Initialisation::kRational;
  if (text == "fisheye") return Initialisation::kFisheye;
  throw InputError(field + " '" + text +
                   "': give auto (orthocal's own start), opencv, rational or fisheye");
}

std::vector<std::string> CameraViews(const detect::ManifestDetection& detections) {
  return detect::ViewIds(detections);
}

CameraCalibration CalibrateCamera(const detect::ManifestDetection& detections,
                                  const CameraCalibrationOptions& options,
                                  const std::function<void(const std::string&)>& progress) {
  const Progress say = [&](const std::string& m) {
    if (progress) progress(m);
  };
  CheckOptions(options);
  const model::CameraModel frame = ModelFrame(detections, options.q);
  const auto t_start = Clock::now();
  CameraCalibration out;
  model::CameraModel& m = out.model;
  m = frame;

  // 1. The start.
  LensEstimate e;
  e.views = ViewsOf(detections);
  const std::vector<int> usable = ScreenViews(&e.views, detections.manifest, &e.notes);
  const CameraStart start =
      StartCamera(&e.views, usable, m.width, m.height, m.levels, options, say);
  out.init_ms = start.ms;
  m.summary.initialisation = start.initialisation;
  m.summary.initial_rms = start.initial_rms;
  if (!start.note.empty()) e.notes.push_back(start.note);
  e.gauge = start.gauge;
  e.shape = start.shape;
  m.gauge_level = e.gauge.level;
  const bool search =
      !options.degree || !options.core || (!options.level_degree && start.max_level_degree > 0);

  // 2.–4. Alternation, outliers, core and degrees.
  try {
    Estimate(&e, start, search, detections, options, &out.trials, say);
  } catch (const NumericalFailure& failure) {
    throw InputError(detections.manifest + ": the lens cannot be fitted to these views (" +
                     failure.what() + "); add views, or give another core or lower degrees");
  }
  out.rms_history = e.history;
  out.notes = e.notes;
  m.outliers = e.outliers;
  const LensShape& shape = e.shape;
  m.core = shape.core;
  m.principal_point = e.gauge.principal_point;  // where the lens's axis meets the image
  out.degree = shape.degree;
  out.radial = shape.radial;
  out.level_degree = shape.level_degree;
  out.terms = LensTerms(shape);
  KeepLatestTrials(&out.trials);
  FinishModel(&e, options.q, say, &out);
  out.fit_ms = MsSince(t_start);

  // 7. The cross-check: every pose and coefficient at once, from the start.
  if (options.crosscheck) {
    say("cross-checking with a joint Ceres refinement");
    const auto t0 = Clock::now();
    JointCrossCheck joint = CrossCheckJointly(e.views, start.poses, shape, e.gauge, options.q, m);
    m.summary.crosscheck_rms = joint.rms;
    m.summary.crosscheck_max = joint.max;
    out.joint = std::move(joint.model);
    out.crosscheck_ms = MsSince(t0);
    out.notes.push_back(joint.note);
  }
  return out;
}

CameraCalibration RefitAtPoses(const detect::ManifestDetection& detections,
                               const CameraCalibration& alone,
                               const std::map<std::string, model::ViewPose>& poses,
                               const Eigen::Vector2d& principal_point,
                               const std::function<void(const std::string&)>& progress) {
  const Progress say = [&](const std::string& m) {
    if (progress) progress(m);
  };
  const model::CameraModel& was = alone.model;
  LensEstimate e;
  e.views = ViewsOf(detections);
  std::map<std::string, const model::CameraView*> old;
  for (const model::CameraView& v : was.views) old[v.id] = &v;
  std::set<std::tuple<std::string, int, int>> outliers;
  for (const model::Outlier& o : was.outliers) outliers.insert({o.image, o.tag_id, o.corner});
  for (BoardView& v : e.views) {
    const auto it = old.find(v.id);
    if (it == old.end()) {  // a view the camera's own calibration screened out
      v.excluded = true;
      continue;
    }
    v.excluded = it->second->excluded;
    v.note = it->second->note;
    const auto pose = poses.find(v.id);
    v.pose = pose != poses.end() ? pose->second : it->second->camera_from_board;
    for (Observation& o : v.obs) {
      o.used = !outliers.count(
          {detections.captures[static_cast<size_t>(o.capture)].image, o.tag, o.corner});
    }
  }
  e.gauge.principal_point = principal_point;
  e.gauge.level = was.gauge_level;
  e.shape.core = was.core;
  e.shape.degree = alone.degree, e.shape.radial = alone.radial;
  e.shape.level_degree = alone.level_degree;
  e.history = alone.rms_history;
  e.outliers = was.outliers;
  CameraCalibration out = alone;
  out.residuals.clear();
  out.uncertainty.reset();
  out.uncertainty_grid = {};
  out.joint.reset();
  model::CameraModel& m = out.model;
  m.principal_point = principal_point;
  m.views.clear();
  const model::CameraSummary before = m.summary;
  m.summary = {};
  m.summary.initialisation = before.initialisation;
  m.summary.initial_rms = before.initial_rms;
  try {
    FinishModel(&e, was.q, say, &out);
  } catch (const NumericalFailure& failure) {
    throw InputError(detections.manifest + ": the lens cannot be fitted at the rig's poses (" +
                     failure.what() + ")");
  }
  return out;
}

model::ViewPose FitPose(const model::CameraModel& m, const std::vector<Eigen::Vector3d>& board,
                        const std::vector<Eigen::Vector2d>& pixel,
                        const std::vector<double>& level) {
  if (board.size() < 4 || board.size() != pixel.size() || level.size() != pixel.size()) {
    throw InputError("a pose needs at least 4 corners, each with its board point, pixel and level");
  }
  if (m.forward.size() != 2) throw InputError("the camera model has no forward map");
  // A start: PnP on the rays in front of the camera, as normalised pinhole points.
  std::vector<cv::Point3d> object;
  std::vector<cv::Point2d> image;
  for (size_t i = 0; i < pixel.size(); ++i) {
    const auto ray = m.Unproject(pixel[i], level[i]);
    if (!ray || ray->z() < 0.2) continue;
    object.emplace_back(board[i].x(), board[i].y(), board[i].z());
    image.emplace_back(ray->x() / ray->z(), ray->y() / ray->z());
  }
  if (object.size() < 4)
    throw InputError("fewer than 4 corners unproject in front of the camera; no pose start");
  cv::Mat rvec, tvec;
  bool planar = true;
  for (const cv::Point3d& p : object) planar = planar && p.z == 0;
  try {
    cv::solvePnP(object, image, cv::Mat::eye(3, 3, CV_64F), cv::Mat(), rvec, tvec, false,
                 planar ? cv::SOLVEPNP_IPPE : cv::SOLVEPNP_ITERATIVE);
  } catch (const cv::Exception& e) {
    throw InputError("no pose start (cv::solvePnP: " + e.err + ")");
  }
  model::ViewPose start;
  start.rotation = Eigen::Vector3d(rvec.at<double>(0), rvec.at<double>(1), rvec.at<double>(2));
  start.translation = Eigen::Vector3d(tvec.at<double>(0), tvec.at<double>(1), tvec.at<double>(2));
  const PolynomialMap lens = LensMapOf(m);
  ViewCorners corners;
  corners.board = board;
  corners.pixel = pixel;
  corners.level = level;
  return SolvePose(Lens::Of(m.core, lens), corners, start);
}

}  // namespace orthocal::camera
