#include "rig_comparison.h"

#include <algorithm>
#include <array>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <utility>
#include <vector>

#include <Eigen/Geometry>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>

#include "orthocal/camera/camera_calibration.h"
#include "orthocal/camera/rig_calibration.h"
#include "orthocal/core/error.h"
#include "scoring.h"
#include "view_comparison.h"

namespace orthocal::compare {
namespace {

// One camera's corners at one moment (its first capture of it: the top level's, where a moment
// was taken at several).
struct Seen {
  std::vector<Eigen::Vector3d> board;
  std::vector<Eigen::Vector2d> pixel;
  std::vector<double> level;
};
using Moments = std::map<std::string, Seen>;  // by moment

Moments SeenBy(const detect::ManifestDetection& d) {
  Moments out;
  std::map<std::string, double> level_of;
  for (const detect::CaptureDetection& c : d.captures) {
    auto it = level_of.find(c.pose);
    if (it != level_of.end() && it->second >= c.level) continue;
    level_of[c.pose] = c.level;
    Seen s;
    for (const detect::DetectedCorner& k : c.detection.corners) {
      s.board.emplace_back(k.board_x, k.board_y, k.board_z);
      s.pixel.emplace_back(k.pixel_x, k.pixel_y);
      s.level.push_back(c.level);
    }
    out[c.pose] = s;
  }
  return out;
}

// A rig's prediction: from camera a's corners at a moment, camera b's pixels of its own board
// points; nullopt where a's pose cannot be found.
struct RigPredictor {
  virtual ~RigPredictor() = default;
  virtual std::optional<std::vector<Eigen::Vector2d>> Predict(size_t a, const Seen& in_a, size_t b,
                                                              const Seen& in_b) const = 0;
};

struct OrthocalRig final : RigPredictor {
  model::RigModel rig;
  std::optional<std::vector<Eigen::Vector2d>> Predict(size_t a, const Seen& in_a, size_t b,
                                                      const Seen& in_b) const override {
    model::ViewPose pose;
    try {
      pose = camera::FitPose(rig.cameras[a].model, in_a.board, in_a.pixel, in_a.level);
    } catch (const InputError&) {
      return std::nullopt;
    }
    const model::ViewPose ab = rig.Between(a, b);
    const model::CameraModel& mb = rig.cameras[b].model;
    std::vector<Eigen::Vector2d> out;
    for (size_t i = 0; i < in_b.board.size(); ++i) {
      const auto q = mb.Project(ab.Apply(pose.Apply(in_b.board[i])), in_b.level[i]);
      out.push_back(q ? *q : Eigen::Vector2d(1e9, 1e9));
    }
    return out;
  }
};

cv::Mat K(const CameraFit& f) {
  return (cv::Mat_<double>(3, 3) << f.fx, 0, f.cx, 0, f.fy, f.cy, 0, 0, 1);
}

struct OpenCvRig final : RigPredictor {
  std::vector<CameraFit> cameras;
  std::vector<cv::Mat> r, t;  // camera c from the reference (identity for it)
  std::optional<std::vector<Eigen::Vector2d>> Predict(size_t a, const Seen& in_a, size_t b,
                                                      const Seen& in_b) const override {
    std::vector<cv::Point3d> obj;
    std::vector<cv::Point2d> img;
    for (size_t i = 0; i < in_a.board.size(); ++i) {
      obj.emplace_back(in_a.board[i].x(), in_a.board[i].y(), in_a.board[i].z());
      img.emplace_back(in_a.pixel[i].x(), in_a.pixel[i].y());
    }
    cv::Mat rvec, tvec;
    if (obj.size() < 4 ||
        !cv::solvePnP(obj, img, K(cameras[a]), cv::Mat(cameras[a].dist), rvec, tvec))
      return std::nullopt;
    cv::Mat ra;
    cv::Rodrigues(rvec, ra);
    const cv::Mat rab = r[b] * r[a].t(), tab = t[b] - rab * t[a];
    cv::Mat rb;
    cv::Rodrigues(rab * ra, rb);
    const cv::Mat tb = rab * tvec + tab;
    std::array<double, 6> pose = {rb.at<double>(0), rb.at<double>(1), rb.at<double>(2),
                                  tb.at<double>(0), tb.at<double>(1), tb.at<double>(2)};
    return ProjectWithPose(cameras[b], pose, in_b.board);
  }
};

// OpenCV's rig: each camera alone (FitCamera, compare's protocol), then each camera with the
// reference by stereoCalibrate on the moments both saw (corners matched by board point), the
// intrinsics refined from there.
OpenCvRig FitOpenCvRig(ClassicalModel kind, const std::vector<Moments>& seen,
                       const std::set<std::string>& held, int reference, int width, int height) {
  OpenCvRig out;
  FitCameraOptions fo;
  fo.use_lu = true;
  fo.max_iterations = 1000;
  fo.start_from_brown5 = true;
  for (const Moments& m : seen) {
    std::vector<View> views;
    for (const auto& [id, s] : m) {
      if (held.count(id) || s.board.size() < 6) continue;
      View v;
      for (size_t i = 0; i < s.board.size(); ++i) {
        v.board.emplace_back(s.board[i].x(), s.board[i].y());
        v.pixel.push_back(s.pixel[i]);
      }
      views.push_back(v);
    }
    out.cameras.push_back(FitCamera(kind, views, width, height, fo));
  }
  const int flags = cv::CALIB_USE_INTRINSIC_GUESS |
                    (kind == ClassicalModel::kRational8 ? cv::CALIB_RATIONAL_MODEL : 0);
  for (size_t c = 0; c < seen.size(); ++c) {
    if (static_cast<int>(c) == reference) {
      out.r.push_back(cv::Mat::eye(3, 3, CV_64F));
      out.t.push_back(cv::Mat::zeros(3, 1, CV_64F));
      continue;
    }
    std::vector<std::vector<cv::Point3f>> obj;
    std::vector<std::vector<cv::Point2f>> ia, ib;
    for (const auto& [id, sa] : seen[static_cast<size_t>(reference)]) {
      const auto it = seen[c].find(id);
      if (held.count(id) || it == seen[c].end()) continue;
      std::map<std::array<double, 3>, Eigen::Vector2d> in_b;
      for (size_t i = 0; i < it->second.board.size(); ++i) {
        const Eigen::Vector3d& p = it->second.board[i];
        in_b[{p.x(), p.y(), p.z()}] = it->second.pixel[i];
      }
      std::vector<cv::Point3f> o;
      std::vector<cv::Point2f> a, b;
      for (size_t i = 0; i < sa.board.size(); ++i) {
        const Eigen::Vector3d& p = sa.board[i];
        const auto q = in_b.find({p.x(), p.y(), p.z()});
        if (q == in_b.end()) continue;
        o.emplace_back(static_cast<float>(p.x()), static_cast<float>(p.y()), 0.f);
        a.emplace_back(static_cast<float>(sa.pixel[i].x()), static_cast<float>(sa.pixel[i].y()));
        b.emplace_back(static_cast<float>(q->second.x()), static_cast<float>(q->second.y()));
      }
      if (o.size() < 6) continue;
      obj.push_back(o), ia.push_back(a), ib.push_back(b);
    }
    if (obj.empty()) throw NumericalFailure("no moment shared with the reference camera");
    CameraFit& fa = out.cameras[static_cast<size_t>(reference)];
    CameraFit& fb = out.cameras[c];
    cv::Mat ka = K(fa), kb = K(fb), da(fa.dist, true), db(fb.dist, true), r, t, e, f;
    cv::stereoCalibrate(
        obj, ia, ib, ka, da, kb, db, cv::Size(width, height), r, t, e, f, flags,
        cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 200, 1e-12));
    for (CameraFit* fit : {&fa, &fb}) {
      const cv::Mat& k = fit == &fa ? ka : kb;
      fit->fx = k.at<double>(0, 0), fit->fy = k.at<double>(1, 1);
      fit->cx = k.at<double>(0, 2), fit->cy = k.at<double>(1, 2);
      const cv::Mat& d = fit == &fa ? da : db;
      fit->dist.assign(d.begin<double>(), d.end<double>());
    }
    out.r.push_back(r);
    out.t.push_back(t);
  }
  return out;
}

// The step of a regular grid every board point lies on (a chessboard's square, a tenth of a
// Kalibr tag); 0 when there is none (mrcal's board mode needs one).
double GridStep(const std::vector<Moments>& seen) {
  std::vector<double> v;
  for (const Moments& m : seen) {
    for (const auto& [id, s] : m) {
      for (const Eigen::Vector3d& b : s.board) v.push_back(b.x()), v.push_back(b.y());
    }
  }
  std::sort(v.begin(), v.end());
  double d = 0;
  for (size_t i = 1; i < v.size(); ++i) {
    if (v[i] - v[i - 1] > 1e-9 && (d == 0 || v[i] - v[i - 1] < d)) d = v[i] - v[i - 1];
  }
  if (!(d > 0) || v.front() < -1e-9) return 0;
  for (int k = 1; k < 50; ++k) {
    const double step = d / k;
    bool on = true;
    for (double x : v) on = on && std::abs(x / step - std::round(x / step)) < 1e-6;
    if (on) return step;
  }
  return 0;
}

// A camera's corners at a moment as JSON lists.
std::pair<nlohmann::json, nlohmann::json> PointsJson(const Seen& s) {
  nlohmann::json board = nlohmann::json::array(), pixel = nlohmann::json::array();
  for (size_t i = 0; i < s.board.size(); ++i) {
    board.push_back({s.board[i].x(), s.board[i].y(), s.board[i].z()});
    pixel.push_back({s.pixel[i].x(), s.pixel[i].y()});
  }
  return {board, pixel};
}

// mrcal's solve of the fold (src/compare/mrcal_baseline.py, rig_main) from OpenCV's rational
// rig: its intrinsics and extrinsics, each training moment's board pose by PnP in the reference
// camera (moments it did not see are left out); the errors of the scored moments, or an error.
nlohmann::json RunMrcalRig(const std::string& python, const OpenCvRig& seed,
                           const std::vector<Moments>& seen,
                           const std::vector<std::string>& moments,
                           const std::set<std::string>& held, bool full, double step, int width,
                           int height) {
  nlohmann::json in;
  in["rig"] = true;
  in["width"] = width, in["height"] = height, in["step"] = step;
  double max_x = 0, max_y = 0;
  for (const Moments& m : seen) {
    for (const auto& [id, s] : m) {
      for (const Eigen::Vector3d& b : s.board)
        max_x = std::max(max_x, b.x()), max_y = std::max(max_y, b.y());
    }
  }
  in["nx"] = static_cast<int>(std::lround(max_x / step)) + 1;
  in["ny"] = static_cast<int>(std::lround(max_y / step)) + 1;
  for (const CameraFit& f : seed.cameras)
    in["seeds"].push_back(
        {{"fx", f.fx}, {"fy", f.fy}, {"cx", f.cx}, {"cy", f.cy}, {"dist", f.dist}});
  in["extrinsics"] = nlohmann::json::array();
  for (size_t c = 1; c < seed.cameras.size(); ++c) {
    cv::Mat w;
    cv::Rodrigues(seed.r[c], w);
    in["extrinsics"].push_back({w.at<double>(0), w.at<double>(1), w.at<double>(2),
                                seed.t[c].at<double>(0), seed.t[c].at<double>(1),
                                seed.t[c].at<double>(2)});
  }
  in["frames"] = nlohmann::json::array();
  in["train"] = nlohmann::json::array();
  int frame = 0;
  for (const std::string& m : moments) {
    const auto in_ref = seen[0].find(m);
    if (held.count(m) || in_ref == seen[0].end() || in_ref->second.board.size() < 6) continue;
    std::vector<cv::Point3d> obj;
    std::vector<cv::Point2d> img;
    for (size_t i = 0; i < in_ref->second.board.size(); ++i) {
      const Eigen::Vector3d& b = in_ref->second.board[i];
      obj.emplace_back(b.x(), b.y(), b.z());
      img.emplace_back(in_ref->second.pixel[i].x(), in_ref->second.pixel[i].y());
    }
    cv::Mat rvec, tvec;
    if (!cv::solvePnP(obj, img, K(seed.cameras[0]), cv::Mat(seed.cameras[0].dist), rvec, tvec))
      continue;
    in["frames"].push_back({rvec.at<double>(0), rvec.at<double>(1), rvec.at<double>(2),
                            tvec.at<double>(0), tvec.at<double>(1), tvec.at<double>(2)});
    for (size_t c = 0; c < seen.size(); ++c) {
      const auto it = seen[c].find(m);
      if (it == seen[c].end()) continue;
      const auto [board, pixel] = PointsJson(it->second);
      in["train"].push_back(
          {{"frame", frame}, {"camera", static_cast<int>(c)}, {"board", board}, {"pixel", pixel}});
    }
    ++frame;
  }
  in["held"] = nlohmann::json::array();
  for (const std::string& m : moments) {
    if (!full && !held.count(m)) continue;
    for (size_t a = 0; a < seen.size(); ++a) {
      const auto ia = seen[a].find(m);
      if (ia == seen[a].end() || ia->second.board.size() < 6) continue;
      for (size_t b = 0; b < seen.size(); ++b) {
        const auto ib = seen[b].find(m);
        if (b == a || ib == seen[b].end()) continue;
        const auto [board_a, pixel_a] = PointsJson(ia->second);
        const auto [board_b, pixel_b] = PointsJson(ib->second);
        in["held"].push_back({{"a", static_cast<int>(a)},
                              {"b", static_cast<int>(b)},
                              {"board_a", board_a},
                              {"pixel_a", pixel_a},
                              {"board_b", board_b},
                              {"pixel_b", pixel_b}});
      }
    }
  }
  return RunMrcalJson(python, in);
}

// A predictor's errors at the scored moments (every moment for the full fit, the held-out ones
// for a fold): every ordered pair of cameras that saw one, a's pose carried into b.
void Score(const RigPredictor& predictor, const std::vector<Moments>& seen,
           const std::vector<std::string>& moments, const std::set<std::string>& held, bool full,
           Accumulator* acc) {
  for (const std::string& m : moments) {
    if (!full && !held.count(m)) continue;
    for (size_t a = 0; a < seen.size(); ++a) {
      const auto in_a = seen[a].find(m);
      if (in_a == seen[a].end() || in_a->second.board.size() < 6) continue;
      for (size_t b = 0; b < seen.size(); ++b) {
        const auto in_b = seen[b].find(m);
        if (b == a || in_b == seen[b].end()) continue;
        const auto predicted = predictor.Predict(a, in_a->second, b, in_b->second);
        if (!predicted) continue;
        for (size_t i = 0; i < predicted->size(); ++i)
          (full ? acc->fit : acc->held).Add(((*predicted)[i] - in_b->second.pixel[i]).norm());
      }
    }
  }
}

}  // namespace

void CompareRig(const detect::ManifestDetection& detections, const CompareOptions& options,
                Comparison* out, const std::function<void(const std::string&)>& say) {
  const auto split = detect::SplitByCamera(detections);
  if (split.size() < 2) throw InputError(detections.manifest + ": a rig needs two cameras");
  std::vector<Moments> seen;
  std::vector<std::string> moments;
  for (const auto& [id, d] : split) {
    seen.push_back(SeenBy(d));
    for (const detect::CaptureDetection& c : d.captures) {
      if (std::find(moments.begin(), moments.end(), c.pose) == moments.end())
        moments.push_back(c.pose);
    }
  }
  out->rig = true;
  out->cameras = static_cast<int>(split.size());
  out->views = static_cast<int>(moments.size());
  const int k = options.folds;
  if (k < 2 || k > static_cast<int>(moments.size())) {
    throw InputError("--folds " + std::to_string(k) + ": give 2 to " +
                     std::to_string(moments.size()) + " (the rig's moments)");
  }
  const int width = split.front().second.captures.front().width;
  const int height = split.front().second.captures.front().height;
  std::vector<std::string> methods = {"orthocal-rig", "opencv-stereo-5", "opencv-stereo-8"};
  const std::string python = MrcalPython();
  const double step = GridStep(seen);
  if (!python.empty() && step > 0) methods.push_back("mrcal-stereo-8");
  if (python.empty())
    out->notes.push_back("rig: mrcal not compared, Debian's python3 with mrcal is not installed");
  else if (!(step > 0))
    out->notes.push_back(
        "rig: mrcal not compared: its board mode needs the corners on a regular grid");
  std::map<std::string, Accumulator> rows;
  for (const std::string& m : methods) {
    rows[m].row.method = m;
    rows[m].row.kind = "geometry";
    rows[m].row.unit = "px";
  }
  for (int fold = -1; fold < k; ++fold) {
    say(fold < 0 ? "rig: fitting every method to every moment"
                 : "rig: fold " + std::to_string(fold + 1) + " of " + std::to_string(k));
    std::set<std::string> held;
    for (size_t i = 0; i < moments.size(); ++i) {
      if (static_cast<int>(i) % k == fold) held.insert(moments[i]);
    }
    std::optional<OpenCvRig> opencv8;  // mrcal's seed
    for (const std::string& method : methods) {
      Accumulator& acc = rows[method];
      if (!acc.row.error.empty()) continue;
      std::unique_ptr<RigPredictor> predictor;
      const auto t0 = Clock::now();
      if (method == "mrcal-stereo-8") {
        if (!opencv8) {
          acc.Fail("no OpenCV rig to seed mrcal from");
          continue;
        }
        say(fold < 0 ? "rig: mrcal on every moment"
                     : "rig: mrcal, fold " + std::to_string(fold + 1));
        const nlohmann::json r =
            RunMrcalRig(python, *opencv8, seen, moments, held, fold < 0, step, width, height);
        if (r.contains("error")) {
          acc.Fail("mrcal: " + r["error"].get<std::string>());
          continue;
        }
        const nlohmann::json& o = r["opencv8"];
        for (double e : o["errors"]) (fold < 0 ? acc.fit : acc.held).Add(e);
        if (fold < 0) {
          acc.row.fit_ms = o["ms"].get<double>();
          acc.row.params = o["params"].get<int>();
          acc.row.note = "mrcal LENSMODEL_OPENCV8 per camera, from OpenCV's rational rig";
        }
        continue;
      }
      try {
        if (method == "orthocal-rig") {
          std::vector<camera::RigCameraInput> inputs;
          for (const auto& [id, d] : split) inputs.push_back({id, detect::WithoutPoses(d, held)});
          camera::RigCalibrationOptions ro;
          ro.camera = options.camera;
          auto p = std::make_unique<OrthocalRig>();
          p->rig = camera::RigModelOf(camera::CalibrateRig(inputs, ro), detections.manifest);
          if (fold < 0) {
            int params = 6 * static_cast<int>(p->rig.moments.size()) +
                         6 * (static_cast<int>(p->rig.cameras.size()) - 1);
            for (const auto& c : p->rig.cameras)
              params += 2 * c.model.forward[0].map.exponents().size() - 3;
            acc.row.params = params;
          }
          predictor = std::move(p);
        } else {
          const ClassicalModel kind =
              method == "opencv-stereo-5" ? ClassicalModel::kBrown5 : ClassicalModel::kRational8;
          auto p = std::make_unique<OpenCvRig>(FitOpenCvRig(kind, seen, held, 0, width, height));
          if (kind == ClassicalModel::kRational8) opencv8 = *p;
          if (fold < 0) {
            int params = 0;
            for (const CameraFit& f : p->cameras) params += 4 + static_cast<int>(f.dist.size());
            acc.row.params = params + 6 * static_cast<int>(moments.size()) +
                             6 * (static_cast<int>(seen.size()) - 1);
          }
          predictor = std::move(p);
        }
      } catch (const std::exception& e) {
        acc.Fail(e.what());
        continue;
      }
      if (fold < 0) acc.row.fit_ms = MsSince(t0);
      Score(*predictor, seen, moments, held, fold < 0, &acc);
    }
  }
  for (const std::string& m : methods) out->rows.push_back(rows[m].Finish());
}

}  // namespace orthocal::compare
