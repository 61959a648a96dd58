#include "view_comparison.h"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>

#include <nlohmann/json.hpp>

#include "mrcal_baseline_script.h"
#include "orthocal/camera/camera_calibration.h"
#include "orthocal/classical/opencv_camera.h"
#include "orthocal/compare/view_pose.h"
#include "orthocal/core/error.h"
#include "orthocal/detect/corner_observations.h"
#include "orthocal/io/atomic_file.h"
#include "scoring.h"

namespace orthocal::compare {
namespace {

// One view's corners, and the halves they are split into: by the physical corner's rank among
// the view's corners (so that one corner at several levels stays in one half), even and odd.
struct HeldView {
  std::vector<Eigen::Vector3d> board;
  std::vector<Eigen::Vector2d> pixel;
  std::vector<double> level;
  std::vector<int> half;
};

HeldView HeldOut(const std::vector<detect::CornerObservation>& obs, int view) {
  HeldView h;
  std::vector<int> keys;
  for (const detect::CornerObservation& o : obs) {
    if (o.view != view) continue;
    h.board.emplace_back(o.board_x, o.board_y, o.board_z);
    h.pixel.emplace_back(o.pixel_x, o.pixel_y);
    h.level.push_back(o.level);
    keys.push_back(o.tag * 4 + o.corner);
  }
  std::vector<int> sorted = keys;
  std::sort(sorted.begin(), sorted.end());
  sorted.erase(std::unique(sorted.begin(), sorted.end()), sorted.end());
  for (int k : keys)
    h.half.push_back(
        static_cast<int>(std::lower_bound(sorted.begin(), sorted.end(), k) - sorted.begin()) % 2);
  return h;
}

// What a method offers the held-out protocol: its projection (at a level) and its normalised
// pinhole coordinates of a pixel, for the pose's start.
struct Method {
  std::function<std::optional<Eigen::Vector2d>(const Eigen::Vector3d&, double)> project;
  std::function<std::optional<Eigen::Vector2d>(const Eigen::Vector2d&, double)> normalise;
};

// The held-out protocol on one view: the pose from one half of its corners, the intrinsics fixed,
// scored on the other half, and the other way round. Adds every scored corner's distance.
void ScoreView(const Method& method, const HeldView& v, Errors* errors) {
  for (int fit_half = 0; fit_half < 2; ++fit_half) {
    std::vector<Eigen::Vector3d> board;
    std::vector<Eigen::Vector2d> pixel;
    std::vector<std::optional<Eigen::Vector2d>> normalised;
    double level = 1.0;
    for (size_t i = 0; i < v.board.size(); ++i) {
      if (v.half[i] != fit_half) continue;
      board.push_back(v.board[i]);
      pixel.push_back(v.pixel[i]);
      normalised.push_back(method.normalise(v.pixel[i], v.level[i]));
      level = v.level[i];
    }
    if (board.size() < 4) continue;
    // One level per view in practice; the pose is shared by the view's levels.
    const std::array<double, 6> pose =
        FitViewPose([&](const Eigen::Vector3d& p) { return method.project(p, level); }, board,
                    normalised, pixel);
    for (size_t i = 0; i < v.board.size(); ++i) {
      if (v.half[i] == fit_half) continue;
      const auto q = method.project(ApplyPose(pose, v.board[i]), v.level[i]);
      errors->Add(q ? (*q - v.pixel[i]).norm() : 1e3);
    }
  }
}

Method OfCameraModel(const model::CameraModel& m) {
  Method out;
  out.project = [&m](const Eigen::Vector3d& p, double level) { return m.Project(p, level); };
  out.normalise = [&m](const Eigen::Vector2d& pixel,
                       double level) -> std::optional<Eigen::Vector2d> {
    const auto ray = m.Unproject(pixel, level);
    if (!ray || ray->z() < 0.2) return std::nullopt;
    return Eigen::Vector2d(ray->x() / ray->z(), ray->y() / ray->z());
  };
  return out;
}

Method OfOpenCv(const CameraFit& fit) {
  Method out;
  out.project = [&fit](const Eigen::Vector3d& p, double) -> std::optional<Eigen::Vector2d> {
    if (!(p.z() > 0)) return std::nullopt;
    return ProjectWithPose(fit, {0, 0, 0, 0, 0, 0}, {p}).front();
  };
  out.normalise = [&fit](const Eigen::Vector2d& pixel, double) -> std::optional<Eigen::Vector2d> {
    return Normalise(fit, {pixel}).front();
  };
  return out;
}

}  // namespace

// Debian's python3 with mrcal (python3-mrcal) and OpenCV's bindings (python3-opencv), or "".
std::string MrcalPython() {
  static const std::string python = [] {
    const char* candidate = "/usr/bin/python3";
    if (::access(candidate, X_OK) != 0) return std::string();
    const std::string probe =
        std::string(candidate) + " -c 'import mrcal, cv2, numpy' >/dev/null 2>&1";
    return std::system(probe.c_str()) == 0 ? std::string(candidate) : std::string();
  }();
  return python;
}

namespace {

// mrcal's OPENCV8 and splined stereographic models on one fold (src/compare/mrcal_baseline.py):
// the training views seeded with OpenCV's rational fit, the held-out views scored by the same
// protocol. Returns its JSON output, or {"error": …}.
nlohmann::json RunMrcal(const std::string& python, const std::vector<View>& train,
                        const std::vector<CameraFit::Pose>& poses, const CameraFit& seed,
                        const std::vector<HeldView>& held, int width, int height) {
  namespace fs = std::filesystem;
  nlohmann::json in;
  in["width"] = width;
  in["height"] = height;
  in["models"] = {"opencv8", "splined"};
  in["seed"] = {
      {"fx", seed.fx}, {"fy", seed.fy}, {"cx", seed.cx}, {"cy", seed.cy}, {"dist", seed.dist}};
  for (size_t v = 0; v < train.size(); ++v) {
    nlohmann::json board = nlohmann::json::array(), pixel = nlohmann::json::array();
    for (size_t i = 0; i < train[v].board.size(); ++i) {
      board.push_back({train[v].board[i].x(), train[v].board[i].y(), 0.0});
      pixel.push_back({train[v].pixel[i].x(), train[v].pixel[i].y()});
    }
    in["train"].push_back({{"board", board}, {"pixel", pixel}, {"pose", poses[v]}});
  }
  in["held"] = nlohmann::json::array();
  for (const HeldView& h : held) {
    nlohmann::json board = nlohmann::json::array(), pixel = nlohmann::json::array();
    for (size_t i = 0; i < h.board.size(); ++i) {
      board.push_back({h.board[i].x(), h.board[i].y(), h.board[i].z()});
      pixel.push_back({h.pixel[i].x(), h.pixel[i].y()});
    }
    in["held"].push_back({{"board", board}, {"pixel", pixel}, {"half", h.half}});
  }
  return RunMrcalJson(python, in);
}

}  // namespace

nlohmann::json RunMrcalJson(const std::string& python, const nlohmann::json& in) {
  namespace fs = std::filesystem;
  const fs::path dir = fs::temp_directory_path() / ("orthocal_mrcal_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const fs::path script = dir / "mrcal_baseline.py", input = dir / "in.json",
                 output = dir / "out.json";
  std::ofstream(script) << kMrcalBaselineScript;
  std::ofstream(input) << in.dump();
  const std::string command = python + " " + script.string() + " " + input.string() + " " +
                              output.string() + " 2>/dev/null";
  nlohmann::json out;
  if (std::system(command.c_str()) != 0 || !fs::exists(output)) {
    out = {{"error", "mrcal's run failed"}};
  } else {
    try {
      out = nlohmann::json::parse(io::ReadFile(output.string()));
    } catch (const std::exception& e) {
      out = {{"error", std::string("mrcal's output is unreadable: ") + e.what()}};
    }
  }
  std::error_code ec;
  fs::remove_all(dir, ec);
  return out;
}

namespace {

// One fold of the multi-view comparison: the held-out views (none at the full fit, fold −1).
struct ViewFold {
  int fold = -1;
  bool full = true;
  std::set<std::string> held;
  std::vector<int> held_views;
};

// orthocal's pinhole at the axis and its poses: mrcal's start where OpenCV's fails. None when a
// view has no pose.
std::optional<CameraFit> OrthocalSeed(const camera::CameraCalibration& c) {
  Eigen::Matrix2d j;
  const Eigen::Vector2d axis = c.model.Forward(Eigen::Vector2d::Zero(), c.model.gauge_level, &j);
  CameraFit f;
  f.model = model::ClassicalModel::kBrown5;
  f.fx = j(0, 0), f.fy = j(1, 1), f.cx = axis.x(), f.cy = axis.y();
  f.dist.assign(5, 0.0);
  f.rms = c.model.summary.rms;
  for (const model::CameraView& v : c.model.views) {
    if (v.excluded || v.corners == 0) continue;
    const model::ViewPose& p = v.camera_from_board;
    f.poses.push_back({p.rotation.x(), p.rotation.y(), p.rotation.z(), p.translation.x(),
                       p.translation.y(), p.translation.z()});
  }
  if (f.poses.size() != c.model.views.size()) return std::nullopt;
  return f;
}

// orthocal, and the joint Ceres refinement of the same model from the same start. Returns
// orthocal's seed for mrcal.
std::optional<CameraFit> ScoreOrthocalViews(const detect::ManifestDetection& training,
                                            const CompareOptions& options, const ViewFold& f,
                                            const std::vector<detect::CornerObservation>& obs,
                                            std::map<std::string, Accumulator>& acc) {
  std::optional<CameraFit> seed;
  try {
    camera::CameraCalibrationOptions o = options.camera;
    o.crosscheck = true;
    const camera::CameraCalibration c = camera::CalibrateCamera(training, o);
    seed = OrthocalSeed(c);
    int used = 0;
    for (const model::CameraView& v : c.model.views) used += v.excluded ? 0 : 1;
    const int params = 2 * c.terms - 3 + 6 * used;
    for (const bool joint : {false, true}) {
      Accumulator& a = acc[joint ? "ceres-joint" : "orthocal"];
      const model::CameraModel& m = joint ? *c.joint : c.model;
      if (f.full) {
        a.row.params = params;
        a.row.fit_rms = m.summary.rms;
        a.row.fit_points = m.summary.observations;
        a.row.fit_ms = joint ? c.crosscheck_ms : c.fit_ms;
        a.row.note = model::CoreName(c.model.core) + " core, degree " + std::to_string(c.degree) +
                     (c.radial > c.degree ? " + radial to " + std::to_string(c.radial) : "") +
                     (joint ? ", solved jointly by Ceres from the alternation's start" : "") +
                     (c.model.outliers.empty() ? ""
                                               : ", " + std::to_string(c.model.outliers.size()) +
                                                     " outlier corners excluded");
        continue;
      }
      const Method method = OfCameraModel(m);
      for (int v : f.held_views) ScoreView(method, HeldOut(obs, v), &a.held);
    }
  } catch (const Error& e) {  // the method failed on this fold: a row, not the end
    acc["orthocal"].Fail(e.what());
    acc["ceres-joint"].Fail(e.what());
  }
  return seed;
}

// The training views as OpenCV takes them: one per pose with at least 6 corners.
std::vector<View> TrainingViews(const std::vector<detect::CornerObservation>& obs,
                                const std::vector<std::string>& ids, const ViewFold& f) {
  std::map<std::string, View> by_pose;
  std::vector<std::string> pose_order;
  for (const detect::CornerObservation& o : obs) {
    const std::string& id = ids[static_cast<size_t>(o.view)];
    if (f.held.count(id)) continue;
    if (!by_pose.count(id)) pose_order.push_back(id);
    by_pose[id].board.emplace_back(o.board_x, o.board_y);
    by_pose[id].pixel.emplace_back(o.pixel_x, o.pixel_y);
  }
  std::vector<View> views;
  for (const std::string& id : pose_order) {
    if (by_pose[id].board.size() >= 6) views.push_back(by_pose[id]);
  }
  return views;
}

// OpenCV's models, one view per pose. Returns mrcal's seed: OpenCV's best fit of 5 to 12
// coefficients.
std::optional<CameraFit> ScoreOpenCvViews(const std::vector<View>& views, const ViewFold& f,
                                          const std::vector<detect::CornerObservation>& obs,
                                          const Comparison& out,
                                          std::map<std::string, Accumulator>& acc) {
  FitCameraOptions cv_options;  // the multi-view protocol
  cv_options.max_iterations = 1000;
  cv_options.use_lu = true;
  cv_options.start_from_brown5 = true;
  cv_options.fix_aspect_ratio = false;
  std::optional<CameraFit> seed;
  for (model::ClassicalModel kind : AllCameraModels()) {
    Accumulator& a = acc[model::ClassicalModelName(kind)];
    try {
      if (views.size() < 2)
        throw InputError(model::ClassicalModelName(kind) +
                         ": fewer than 2 training views with 6 corners");
      const auto t0 = Clock::now();
      const CameraFit fit = FitCamera(kind, views, out.width, out.height, cv_options);
      if (kind != model::ClassicalModel::kFisheye4 && std::isfinite(fit.rms) &&
          (!seed || fit.rms < seed->rms))
        seed = fit;
      const double ms = MsSince(t0);
      if (f.full) {
        a.row.params = fit.params;
        a.row.fit_rms = fit.rms;
        a.row.fit_points = static_cast<int>(obs.size());
        a.row.fit_ms = ms;
        a.row.intrinsics = std::array<double, 4>{fit.fx, fit.fy, fit.cx, fit.cy};
        a.row.dist = fit.dist;
        a.row.note = fit.flags + "; OpenCV's RMS " + Fixed(fit.rms, 4) + " px over " +
                     std::to_string(views.size()) + " views";
        continue;
      }
      const Method method = OfOpenCv(fit);
      for (int v : f.held_views) ScoreView(method, HeldOut(obs, v), &a.held);
    } catch (const Error& e) {  // the method failed on this fold: a row, not the end
      a.Fail(e.what());
    }
  }
  return seed;
}

// mrcal's OPENCV8 and splined models from `seed`.
void ScoreMrcal(const std::string& python, const std::vector<View>& views, const CameraFit& seed,
                const ViewFold& f, const std::vector<detect::CornerObservation>& obs,
                const Comparison& out, std::map<std::string, Accumulator>& acc) {
  std::vector<HeldView> held_out;
  if (!f.full) {
    for (int v : f.held_views) held_out.push_back(HeldOut(obs, v));
  }
  const nlohmann::json r =
      RunMrcal(python, views, seed.poses, seed, held_out, out.width, out.height);
  for (const char* model : {"opencv8", "splined"}) {
    Accumulator& a = acc[std::string("mrcal-") + model];
    if (r.contains("error")) {
      a.Fail("mrcal: " + r["error"].get<std::string>());
      continue;
    }
    const nlohmann::json& m = r.at(model);
    if (f.full) {
      a.row.params = m.at("params").get<int>();
      a.row.fit_rms = m.at("fit_rms").get<double>();
      a.row.fit_points = static_cast<int>(obs.size());
      a.row.fit_ms = m.at("ms").get<double>();
      a.row.note = std::string(model) == "splined"
                       ? "mrcal " + m.value("lensmodel", std::string()) +
                             ", from the OPENCV8 fit; regularised, no outlier rejection"
                       : "mrcal LENSMODEL_OPENCV8, from " + model::ClassicalModelName(seed.model) +
                             "; regularised";
      continue;
    }
    for (double e : m.at("errors")) a.held.Add(e);
  }
}

}  // namespace

void CompareViews(const detect::ManifestDetection& detections, const CompareOptions& options,
                  Comparison* out, const std::function<void(const std::string&)>& say) {
  const std::vector<std::string> ids = detect::ViewIds(detections);
  const std::vector<detect::CornerObservation> obs = detect::CornerObservations(detections);
  const int k = options.folds;
  if (k < 2 || k > static_cast<int>(ids.size())) {
    throw InputError("folds " + std::to_string(k) + ": give 2 to " + std::to_string(ids.size()) +
                     " (the number of views: a multi-view set is folded by view)");
  }
  out->views = static_cast<int>(ids.size());
  std::map<std::string, Accumulator> acc;
  std::vector<std::string> order = {"orthocal", "ceres-joint"};
  for (model::ClassicalModel m : AllCameraModels()) order.push_back(model::ClassicalModelName(m));
  const std::string python = MrcalPython();
  if (!python.empty()) {
    order.push_back("mrcal-opencv8");
    order.push_back("mrcal-splined");
  } else {
    out->notes.push_back(
        "mrcal: not compared, Debian's python3 with mrcal is not installed (apt install "
        "python3-mrcal)");
  }
  for (const std::string& m : order) {
    acc[m].row.method = m;
    acc[m].row.kind = "geometry";
    acc[m].row.unit = "px";
  }
  for (int fold = -1; fold < k; ++fold) {
    ViewFold f;
    f.fold = fold;
    f.full = fold < 0;
    say(f.full ? "geometry: fitting every method to every view"
               : "geometry: fold " + std::to_string(fold + 1) + " of " + std::to_string(k));
    for (size_t v = 0; v < ids.size(); ++v) {
      if (static_cast<int>(v) % k == fold) {
        f.held.insert(ids[v]);
        f.held_views.push_back(static_cast<int>(v));
      }
    }
    const detect::ManifestDetection training =
        f.full ? detections : detect::WithoutPoses(detections, f.held);
    const std::optional<CameraFit> orthocal_seed =
        ScoreOrthocalViews(training, options, f, obs, acc);
    const std::vector<View> views = TrainingViews(obs, ids, f);
    std::optional<CameraFit> seed = ScoreOpenCvViews(views, f, obs, *out, acc);
    if (python.empty()) continue;
    // mrcal, seeded with OpenCV's best fit of the pinhole family, or (where that is off by more
    // than a pixel) with orthocal's poses and its pinhole at the axis.
    if ((!seed || !(seed->rms < 1.0)) && orthocal_seed &&
        orthocal_seed->poses.size() == views.size())
      seed = orthocal_seed;
    if (!seed) {
      acc["mrcal-opencv8"].Fail("no OpenCV fit to seed mrcal from");
      acc["mrcal-splined"].Fail("no OpenCV fit to seed mrcal from");
      continue;
    }
    say(f.full ? "geometry: mrcal on every view"
               : "geometry: mrcal, fold " + std::to_string(fold + 1));
    ScoreMrcal(python, views, *seed, f, obs, *out, acc);
  }
  for (const std::string& m : order) {
    Accumulator& a = acc[m];
    const double fit_rms = a.row.fit_rms;
    const int fit_points = a.row.fit_points;
    ComparisonRow row = a.Finish();
    row.fit_rms = fit_rms;  // the full fits report their own RMS
    row.fit_points = fit_points;
    out->rows.push_back(row);
  }
}

}  // namespace orthocal::compare
