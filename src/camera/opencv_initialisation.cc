#include "opencv_initialisation.h"

#include <algorithm>
#include <array>
#include <optional>
#include <string>
#include <cfloat>
#include <cmath>
#include <limits>
#include <set>

#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>

#include "orthocal/core/error.h"

namespace orthocal::camera {
namespace {

// Corners per view given to OpenCV: enough for the poses and a rough lens, few enough to be
// quick (the alternation refines everything on all corners).
constexpr int kCornersPerView = 24;
// The auto choice also tries cv::fisheye when the rational fit is worse than this (px) or the
// views reach this far from the axis.
constexpr double kPoorRms = 1.0;
constexpr double kWideAngle = 60.0 * M_PI / 180.0;

struct Subsample {
  std::vector<std::vector<cv::Point3d>> object;
  std::vector<std::vector<cv::Point2d>> image;
};

// Each view's distinct board points (the first observation of each), evenly thinned.
Subsample Thin(const std::vector<ViewCorners>& views) {
  Subsample s;
  for (const ViewCorners& v : views) {
    std::vector<int> rows;
    std::set<std::array<double, 3>> seen;
    for (int i = 0; i < v.size(); ++i) {
      const Eigen::Vector3d& b = v.board[static_cast<size_t>(i)];
      if (seen.insert({b.x(), b.y(), b.z()}).second) rows.push_back(i);
    }
    const double step = std::max(1.0, static_cast<double>(rows.size()) / kCornersPerView);
    std::vector<cv::Point3d> object;
    std::vector<cv::Point2d> image;
    for (double k = 0; k < static_cast<double>(rows.size()); k += step) {
      const int i = rows[static_cast<size_t>(k)];
      const Eigen::Vector3d& b = v.board[static_cast<size_t>(i)];
      object.emplace_back(b.x(), b.y(), b.z());
      image.emplace_back(v.pixel[static_cast<size_t>(i)].x(), v.pixel[static_cast<size_t>(i)].y());
    }
    s.object.push_back(object);
    s.image.push_back(image);
  }
  return s;
}

void Finish(OpenCvStart* out, const cv::Matx33d& k, const std::vector<cv::Mat>& rvecs, const std::vector<cv::Mat>& tvecs) {
  out->fx = k(0, 0);
  out->fy = k(1, 1);
  out->principal_point = Eigen::Vector2d(k(0, 2), k(1, 2));
  for (size_t i = 0; i < rvecs.size(); ++i) {
    const cv::Vec3d r(rvecs[i]), t(tvecs[i]);
    model::ViewPose p;
    p.rotation = Eigen::Vector3d(r[0], r[1], r[2]);
    p.translation = Eigen::Vector3d(t[0], t[1], t[2]);
    out->poses.push_back(p);
  }
}

bool Usable(const OpenCvStart& s) {
  bool ok = std::isfinite(s.rms) && std::isfinite(s.fx) && std::isfinite(s.fy) && s.fx > 0 && s.fy > 0 &&
            s.principal_point.allFinite();
  for (const model::ViewPose& p : s.poses) ok = ok && p.rotation.allFinite() && p.translation.allFinite() && p.translation.z() > 0;
  return ok;
}

// calibrateCamera in two stages: k1, k2, p1, p2 from OpenCV's own start, then the rational
// model from there (a rational model started cold often stalls in a poor minimum).
OpenCvStart Rational(const Subsample& s, const cv::Size& size) {
  OpenCvStart out;
  out.model = "opencv-rational-8";
  std::vector<std::vector<cv::Point3f>> object(s.object.size());
  std::vector<std::vector<cv::Point2f>> image(s.image.size());
  for (size_t v = 0; v < s.object.size(); ++v) {
    for (const cv::Point3d& p : s.object[v]) object[v].emplace_back(p);
    for (const cv::Point2d& p : s.image[v]) image[v].emplace_back(p);
  }
  const cv::TermCriteria criteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 40, 1e-10);
  cv::Mat k = cv::Mat::eye(3, 3, CV_64F), d = cv::Mat::zeros(8, 1, CV_64F);
  std::vector<cv::Mat> rvecs, tvecs;
  const double first = cv::calibrateCamera(object, image, size, k, d, rvecs, tvecs, cv::CALIB_FIX_K3 | cv::CALIB_USE_LU, criteria);
  cv::Mat k2 = k.clone(), d2 = d.clone();
  std::vector<cv::Mat> rvecs2, tvecs2;
  double second = std::numeric_limits<double>::infinity();
  try {
    second = cv::calibrateCamera(object, image, size, k2, d2, rvecs2, tvecs2,
                                 cv::CALIB_RATIONAL_MODEL | cv::CALIB_USE_INTRINSIC_GUESS | cv::CALIB_USE_LU, criteria);
  } catch (const cv::Exception&) {
  }
  if (second < first) {
    out.rms = second;
    Finish(&out, cv::Matx33d(k2), rvecs2, tvecs2);
  } else {
    out.model = "opencv-4";
    out.rms = first;
    Finish(&out, cv::Matx33d(k), rvecs, tvecs);
  }
  return out;
}

// cv::fisheye in two stages, k1 alone and then k1..k4, from its own start or, where that fails
// (its per-view homography start breaks on some steep views), from an equidistant guess: f = the
// image's half-diagonal over 90°, the principal point at the centre.
OpenCvStart Fisheye(const Subsample& s, const cv::Size& size) {
  OpenCvStart out;
  out.model = "opencv-fisheye-4";
  const cv::TermCriteria criteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 60, 1e-10);
  const int flags = cv::fisheye::CALIB_RECOMPUTE_EXTRINSIC | cv::fisheye::CALIB_FIX_SKEW;
  const int first_stage = flags | cv::fisheye::CALIB_FIX_K2 | cv::fisheye::CALIB_FIX_K3 | cv::fisheye::CALIB_FIX_K4;
  cv::Mat k = cv::Mat::eye(3, 3, CV_64F), d = cv::Mat::zeros(4, 1, CV_64F);
  std::vector<cv::Mat> rvecs, tvecs;
  try {
    cv::fisheye::calibrate(s.object, s.image, size, k, d, rvecs, tvecs, first_stage, criteria);
  } catch (const cv::Exception&) {
    const double f = 0.5 * std::hypot(size.width, size.height) / (0.5 * M_PI);
    k = (cv::Mat_<double>(3, 3) << f, 0, 0.5 * (size.width - 1), 0, f, 0.5 * (size.height - 1), 0, 0, 1);
    d = cv::Mat::zeros(4, 1, CV_64F);
    cv::fisheye::calibrate(s.object, s.image, size, k, d, rvecs, tvecs, first_stage | cv::fisheye::CALIB_USE_INTRINSIC_GUESS,
                           criteria);
  }
  // The first stage's RMS, at its own parameters.
  std::vector<cv::Point2d> projected;
  double sum2 = 0;
  size_t count = 0;
  for (size_t v = 0; v < s.object.size(); ++v) {
    cv::fisheye::projectPoints(s.object[v], projected, rvecs[v], tvecs[v], k, d);
    for (size_t i = 0; i < projected.size(); ++i) {
      const cv::Point2d e = projected[i] - s.image[v][i];
      sum2 += e.dot(e);
    }
    count += projected.size();
  }
  out.rms = std::sqrt(sum2 / std::max<size_t>(1, count));
  cv::Mat k2 = k.clone(), d2 = d.clone();
  std::vector<cv::Mat> rvecs2, tvecs2;
  try {
    const double rms = cv::fisheye::calibrate(s.object, s.image, size, k2, d2, rvecs2, tvecs2,
                                              flags | cv::fisheye::CALIB_USE_INTRINSIC_GUESS, criteria);
    if (rms < out.rms) {
      out.rms = rms;
      k = k2;
      rvecs = rvecs2;
      tvecs = tvecs2;
    }
  } catch (const cv::Exception&) {
    // k1 alone is start enough.
  }
  Finish(&out, cv::Matx33d(k), rvecs, tvecs);
  return out;
}

// The largest angle from the optical axis of any corner, at the start's poses.
double WidestAngle(const OpenCvStart& s, const std::vector<ViewCorners>& views) {
  double widest = 0;
  for (size_t v = 0; v < views.size() && v < s.poses.size(); ++v) {
    const Eigen::Matrix3d r = s.poses[v].RotationMatrix();
    for (const Eigen::Vector3d& b : views[v].board) {
      const Eigen::Vector3d p = r * b + s.poses[v].translation;
      widest = std::max(widest, std::atan2(std::hypot(p.x(), p.y()), p.z()));
    }
  }
  return widest;
}

}  // namespace

OpenCvStart StartFromOpenCv(const std::vector<ViewCorners>& views, int width, int height, Initialisation choice) {
  const Subsample s = Thin(views);
  const cv::Size size(width, height);
  auto attempt = [&](bool fisheye, std::string* error) -> std::optional<OpenCvStart> {
    try {
      OpenCvStart start = fisheye ? Fisheye(s, size) : Rational(s, size);
      if (Usable(start)) return start;
      *error = (fisheye ? "cv::fisheye::calibrate" : "cv::calibrateCamera") + std::string(" returned unusable parameters");
    } catch (const cv::Exception& e) {
      *error = (fisheye ? "cv::fisheye::calibrate: " : "cv::calibrateCamera: ") + e.err;
    }
    return std::nullopt;
  };
  std::string rational_error, fisheye_error;
  std::optional<OpenCvStart> rational, fisheye;
  if (choice != Initialisation::kFisheye) rational = attempt(false, &rational_error);
  bool try_fisheye = choice == Initialisation::kFisheye;
  std::string why;
  if (choice == Initialisation::kAuto) {
    if (!rational) {
      try_fisheye = true, why = "the rational model failed";
    } else if (rational->rms > kPoorRms) {
      try_fisheye = true, why = "the rational model's RMS is " + std::to_string(rational->rms) + " px";
    } else if (WidestAngle(*rational, views) > kWideAngle) {
      try_fisheye = true, why = "the views reach " + std::to_string(static_cast<int>(WidestAngle(*rational, views) * 180 / M_PI)) +
                                " degrees from the axis";
    }
  }
  if (try_fisheye) fisheye = attempt(true, &fisheye_error);
  std::optional<OpenCvStart> best = rational;
  if (fisheye && (!best || fisheye->rms < best->rms)) best = fisheye;
  if (!best) {
    std::string reasons = rational_error;
    if (!fisheye_error.empty()) reasons += (reasons.empty() ? "" : "; ") + fisheye_error;
    throw InputError("the OpenCV initialisation failed (" + reasons +
                     "); check the target spec, or force the other model with the initialisation option");
  }
  best->note = "started from " + best->model + " (RMS " + std::to_string(best->rms).substr(0, 6) + " px on up to " +
               std::to_string(kCornersPerView) + " corners per view)";
  if (!why.empty()) {
    best->note += "; cv::fisheye was tried too because " + why +
                  (fisheye ? " (RMS " + std::to_string(fisheye->rms).substr(0, 6) + " px)" : " and failed: " + fisheye_error);
  }
  return *best;
}

}  // namespace orthocal::camera
