#include "opencv_initialisation.h"

#include <algorithm>
#include <array>
#include <cfloat>
#include <cmath>
#include <limits>
#include <optional>
#include <string>

#include "orthocal/classical/opencv_camera.h"
#include "orthocal/core/error.h"

namespace orthocal::camera {
namespace {

using classical::CameraFit;
using classical::FitCamera;
using classical::FitCameraOptions;
using classical::View;

// Corners per view given to OpenCV: enough for the poses and a rough lens, few enough to be
// quick (the alternation refines everything on all corners).
constexpr int kCornersPerView = 24;
// The auto choice also tries cv::fisheye when the rational fit is worse than this (px) or the
// views reach this far from the axis.
constexpr double kPoorRms = 1.0;
constexpr double kWideAngle = 60.0 * M_PI / 180.0;

// Each view's distinct board points (the first observation of each), evenly thinned.
std::vector<View> Thin(const std::vector<ViewCorners>& views) {
  std::vector<View> out;
  for (const ViewCorners& v : views) {
    View thin;
    for (const int i : ThinnedRows(v, kCornersPerView)) {
      thin.board.push_back(v.board[static_cast<size_t>(i)].head<2>());
      thin.pixel.push_back(v.pixel[static_cast<size_t>(i)]);
    }
    out.push_back(thin);
  }
  return out;
}

OpenCvStart StartOf(const CameraFit& fit) {
  OpenCvStart out;
  out.model = model::ClassicalModelName(fit.model);
  out.rms = fit.rms;
  out.fx = fit.fx;
  out.fy = fit.fy;
  out.principal_point = Eigen::Vector2d(fit.cx, fit.cy);
  for (const std::array<double, 6>& p : fit.poses) {
    model::ViewPose pose;
    pose.rotation = Eigen::Vector3d(p[0], p[1], p[2]);
    pose.translation = Eigen::Vector3d(p[3], p[4], p[5]);
    out.poses.push_back(pose);
  }
  return out;
}

bool Usable(const OpenCvStart& s) {
  bool ok = std::isfinite(s.rms) && std::isfinite(s.fx) && std::isfinite(s.fy) && s.fx > 0 &&
            s.fy > 0 && s.principal_point.allFinite();
  for (const model::ViewPose& p : s.poses)
    ok = ok && p.rotation.allFinite() && p.translation.allFinite() && p.translation.z() > 0;
  return ok;
}

// A start from OpenCV's model, quickly: few iterations on the thinned corners, the aspect ratio
// free, and the rational model started from the 5-coefficient fit (a rational model started
// cold often stalls in a poor minimum); the 5-coefficient fit when the rational one fails.
OpenCvStart Fit(model::ClassicalModel model, const std::vector<View>& views, int width,
                int height) {
  FitCameraOptions o;
  o.max_iterations = 40;
  o.use_lu = true;
  o.start_from_brown5 = true;
  o.fix_aspect_ratio = false;
  try {
    return StartOf(FitCamera(model, views, width, height, o));
  } catch (const NumericalFailure&) {
    if (model != model::ClassicalModel::kRational8) throw;
    return StartOf(FitCamera(model::ClassicalModel::kBrown5, views, width, height, o));
  }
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

OpenCvStart StartFromOpenCv(const std::vector<ViewCorners>& views, int width, int height,
                            Initialisation choice) {
  const std::vector<View> thin = Thin(views);
  auto attempt = [&](bool fisheye, std::string* error) -> std::optional<OpenCvStart> {
    try {
      OpenCvStart start =
          Fit(fisheye ? model::ClassicalModel::kFisheye4 : model::ClassicalModel::kRational8, thin,
              width, height);
      if (Usable(start)) return start;
      *error = (fisheye ? "cv::fisheye::calibrate" : "cv::calibrateCamera") +
               std::string(" returned unusable parameters");
    } catch (const Error& e) {
      *error = e.what();
    }
    return std::nullopt;
  };
  std::string rational_error, fisheye_error;
  std::optional<OpenCvStart> rational, fisheye;
  if (choice != Initialisation::kFisheye) rational = attempt(false, &rational_error);
  bool try_fisheye = choice == Initialisation::kFisheye;
  std::string why;
  if (choice == Initialisation::kOpenCv || choice == Initialisation::kAuto) {
    if (!rational) {
      try_fisheye = true, why = "the rational model failed";
    } else if (rational->rms > kPoorRms) {
      try_fisheye = true,
      why = "the rational model's RMS is " + std::to_string(rational->rms) + " px";
    } else if (WidestAngle(*rational, views) > kWideAngle) {
      try_fisheye = true,
      why = "the views reach " +
            std::to_string(static_cast<int>(WidestAngle(*rational, views) * 180 / M_PI)) +
            " degrees from the axis";
    }
  }
  if (try_fisheye) fisheye = attempt(true, &fisheye_error);
  std::optional<OpenCvStart> best = rational;
  if (fisheye && (!best || fisheye->rms < best->rms)) best = fisheye;
  if (!best) {
    std::string reasons = rational_error;
    if (!fisheye_error.empty()) reasons += (reasons.empty() ? "" : "; ") + fisheye_error;
    throw InputError(
        "the OpenCV initialisation failed (" + reasons +
        "); check the target spec, or force the other model with the initialisation option");
  }
  best->note = "started from " + best->model + " (RMS " + std::to_string(best->rms).substr(0, 6) +
               " px on up to " + std::to_string(kCornersPerView) + " corners per view)";
  if (!why.empty()) {
    best->note += "; cv::fisheye was tried too because " + why +
                  (fisheye ? " (RMS " + std::to_string(fisheye->rms).substr(0, 6) + " px)"
                           : " and failed: " + fisheye_error);
  }
  return *best;
}

}  // namespace orthocal::camera
