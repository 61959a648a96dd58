#include "orthocal/classical/opencv_camera.h"

#include <cfloat>
#include <cmath>

#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>

#include "orthocal/core/error.h"

namespace orthocal::classical {
namespace {

std::vector<cv::Point3d> Board3d(const std::vector<Eigen::Vector2d>& board) {
  std::vector<cv::Point3d> out;
  out.reserve(board.size());
  for (const Eigen::Vector2d& b : board) out.emplace_back(b.x(), b.y(), 0.0);
  return out;
}

std::vector<cv::Point2d> Pixels(const std::vector<Eigen::Vector2d>& pixel) {
  std::vector<cv::Point2d> out;
  out.reserve(pixel.size());
  for (const Eigen::Vector2d& p : pixel) out.emplace_back(p.x(), p.y());
  return out;
}

// Zhang's constraints h1ᵀωh2 = 0 and h1ᵀωh1 = h2ᵀωh2, ω = diag(1/f², 1/f², 1) after moving the
// principal point to the origin, solved for u = 1/f² in least squares.
double FocalGuess(const View& view, double cx, double cy, int width, int height) {
  const double fallback = std::max(width, height);
  const cv::Mat h = cv::findHomography(Pixels(view.board), Pixels(view.pixel), 0);
  if (h.empty()) return fallback;
  cv::Matx33d hm(h);
  const cv::Matx33d shift(1, 0, -cx, 0, 1, -cy, 0, 0, 1);
  hm = shift * hm;
  const double a1 = hm(0, 0) * hm(0, 1) + hm(1, 0) * hm(1, 1), b1 = hm(2, 0) * hm(2, 1);
  const double a2 =
      hm(0, 0) * hm(0, 0) + hm(1, 0) * hm(1, 0) - hm(0, 1) * hm(0, 1) - hm(1, 1) * hm(1, 1);
  const double b2 = hm(2, 0) * hm(2, 0) - hm(2, 1) * hm(2, 1);
  const double u = -(a1 * b1 + a2 * b2) / (a1 * a1 + a2 * a2);
  const double f = 1.0 / std::sqrt(u);
  if (!(u > 0) || !std::isfinite(f) || f < 0.1 * fallback || f > 20 * fallback) return fallback;
  return f;
}

// What OpenCV's calibrations take, and what they give back besides the fit.
struct CalibrationInput {
  std::vector<std::vector<cv::Point3d>> object;
  std::vector<std::vector<cv::Point2d>> image;
  cv::Size size;
  int width = 0, height = 0;
  double cx = 0, cy = 0;
  bool single = false;
  cv::TermCriteria criteria;
};
struct CalibrationOutput {
  cv::Matx33d k;
  std::vector<cv::Mat> rvecs, tvecs;
};

// cv::fisheye::calibrate from our focal guess, or where its own start breaks, from an
// equidistant one.
void FitFisheye(const std::vector<View>& views, const CalibrationInput& in, CameraFit& fit,
                CalibrationOutput& out) {
  const auto& [object, image, size, width, height, cx, cy, single, criteria] = in;
  cv::Matx33d& k = out.k;
  std::vector<cv::Mat>& rvecs = out.rvecs;
  std::vector<cv::Mat>& tvecs = out.tvecs;
  int flags = cv::fisheye::CALIB_RECOMPUTE_EXTRINSIC | cv::fisheye::CALIB_FIX_SKEW;
  fit.flags = "fisheye::CALIB_RECOMPUTE_EXTRINSIC | CALIB_FIX_SKEW";
  // fisheye::calibrate starts from its own guess unless told otherwise; give it ours always.
  const double f = FocalGuess(views.front(), cx, cy, width, height);
  k(0, 0) = k(1, 1) = f;
  flags |= cv::fisheye::CALIB_USE_INTRINSIC_GUESS;
  fit.flags += " | CALIB_USE_INTRINSIC_GUESS";
  if (single) {
    flags |= cv::fisheye::CALIB_FIX_PRINCIPAL_POINT;
    fit.flags += " | CALIB_FIX_PRINCIPAL_POINT";
  }
  // fisheye wants float or double 3-channel points; vectors of Point3d are that.
  cv::Mat d = cv::Mat::zeros(4, 1, CV_64F);
  cv::Mat km(k);
  try {
    fit.rms = cv::fisheye::calibrate(object, image, size, km, d, rvecs, tvecs, flags, criteria);
  } catch (const cv::Exception&) {
    // Its per-view homography start breaks on some steep views: start again from an
    // equidistant guess (f = the half-diagonal over 90°), k1 alone first, then all four.
    const double f0 = 0.5 * std::hypot(width, height) / (0.5 * M_PI);
    km = (cv::Mat_<double>(3, 3) << f0, 0, cx, 0, f0, cy, 0, 0, 1);
    d = cv::Mat::zeros(4, 1, CV_64F);
    rvecs.clear(), tvecs.clear();
    const int k1_only =
        flags | cv::fisheye::CALIB_FIX_K2 | cv::fisheye::CALIB_FIX_K3 | cv::fisheye::CALIB_FIX_K4;
    fit.rms = cv::fisheye::calibrate(object, image, size, km, d, rvecs, tvecs, k1_only, criteria);
    fit.flags += "; from an equidistant guess, k1 first";
    cv::Mat k2 = km.clone(), d2 = d.clone();
    std::vector<cv::Mat> r2, t2;
    try {
      const double rms =
          cv::fisheye::calibrate(object, image, size, k2, d2, r2, t2, flags, criteria);
      if (rms < fit.rms) fit.rms = rms, km = k2, d = d2, rvecs = r2, tvecs = t2;
    } catch (const cv::Exception&) {
      fit.flags += " (k2..k4 did not converge: k1 alone)";
    }
  }
  k = cv::Matx33d(km);
  fit.dist.assign(d.begin<double>(), d.end<double>());
  fit.params = (single ? 2 : 4) + 4;
}

// cv::calibrateCamera with 5, 8 or 12 coefficients.
void FitPinhole(model::ClassicalModel model, const std::vector<View>& views,
                const CalibrationInput& in, const FitCameraOptions& options, CameraFit& fit,
                CalibrationOutput& out) {
  const auto& [object, image, size, width, height, cx, cy, single, criteria] = in;
  cv::Matx33d& k = out.k;
  int flags = 0;
  fit.flags = "";
  if (single || options.fix_aspect_ratio) {
    flags |= cv::CALIB_FIX_ASPECT_RATIO;
    fit.flags = "CALIB_FIX_ASPECT_RATIO";
  }
  if (options.use_lu) {
    flags |= cv::CALIB_USE_LU;
    fit.flags += std::string(fit.flags.empty() ? "" : " | ") + "CALIB_USE_LU";
  }
  int coefficients = 5;
  if (model == model::ClassicalModel::kRational8) {
    flags |= cv::CALIB_RATIONAL_MODEL;
    fit.flags += " | CALIB_RATIONAL_MODEL";
    coefficients = 8;
  } else if (model == model::ClassicalModel::kThinPrism12) {
    flags |= cv::CALIB_RATIONAL_MODEL | cv::CALIB_THIN_PRISM_MODEL;
    fit.flags += " | CALIB_RATIONAL_MODEL | CALIB_THIN_PRISM_MODEL";
    coefficients = 12;
  }
  if (single) {
    const double f = FocalGuess(views.front(), cx, cy, width, height);
    k(0, 0) = k(1, 1) = f;
    flags |= cv::CALIB_USE_INTRINSIC_GUESS | cv::CALIB_FIX_PRINCIPAL_POINT;
    fit.flags += " | CALIB_USE_INTRINSIC_GUESS | CALIB_FIX_PRINCIPAL_POINT";
  }
  // calibrateCamera takes single-precision points only.
  std::vector<std::vector<cv::Point3f>> object_f(object.size());
  std::vector<std::vector<cv::Point2f>> image_f(image.size());
  for (size_t v = 0; v < object.size(); ++v) {
    for (const cv::Point3d& p : object[v]) object_f[v].emplace_back(p);
    for (const cv::Point2d& p : image[v]) image_f[v].emplace_back(p);
  }
  cv::Mat km(k);
  cv::Mat d = cv::Mat::zeros(coefficients, 1, CV_64F);
  if (options.start_from_brown5 && coefficients > 5 && !single) {
    // The 5-coefficient fit first; its intrinsics and coefficients start the richer model.
    const CameraFit five = FitCamera(
        model::ClassicalModel::kBrown5, views, width, height,
        FitCameraOptions{options.max_iterations, options.use_lu, false, options.fix_aspect_ratio});
    km = (cv::Mat_<double>(3, 3) << five.fx, 0, five.cx, 0, five.fy, five.cy, 0, 0, 1);
    for (int i = 0; i < 5; ++i) d.at<double>(i) = five.dist[static_cast<size_t>(i)];
    flags |= cv::CALIB_USE_INTRINSIC_GUESS;
    fit.flags += " | CALIB_USE_INTRINSIC_GUESS (from opencv-5)";
  }
  fit.rms =
      cv::calibrateCamera(object_f, image_f, size, km, d, out.rvecs, out.tvecs, flags, criteria);
  k = cv::Matx33d(km);
  fit.dist.assign(d.begin<double>(), d.end<double>());
  fit.dist.resize(coefficients);
  fit.params = (single ? 1 : 3) + coefficients;
}

}  // namespace

std::vector<model::ClassicalModel> AllCameraModels() {
  return {model::ClassicalModel::kBrown5, model::ClassicalModel::kRational8,
          model::ClassicalModel::kThinPrism12, model::ClassicalModel::kFisheye4};
}

CameraFit FitCamera(model::ClassicalModel model, const std::vector<View>& views, int width,
                    int height, const FitCameraOptions& options) {
  const std::string name = model::ClassicalModelName(model);
  if (views.empty()) throw InputError(name + ": no views to calibrate");
  CalibrationInput in;
  for (const View& v : views) {
    if (v.board.size() < 4 || v.board.size() != v.pixel.size()) {
      throw InputError(name + ": every view needs at least 4 corners with their pixels");
    }
    in.object.push_back(Board3d(v.board));
    in.image.push_back(Pixels(v.pixel));
  }
  in.single = views.size() == 1;
  in.size = cv::Size(width, height);
  in.width = width, in.height = height;
  in.cx = 0.5 * (width - 1), in.cy = 0.5 * (height - 1);
  in.criteria = cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS,
                                 options.max_iterations, DBL_EPSILON);
  CameraFit fit;
  fit.model = model;
  CalibrationOutput out;
  out.k = cv::Matx33d(1, 0, in.cx, 0, 1, in.cy, 0, 0, 1);
  try {
    if (model == model::ClassicalModel::kFisheye4) {
      FitFisheye(views, in, fit, out);
    } else {
      FitPinhole(model, views, in, options, fit, out);
    }
  } catch (const cv::Exception& e) {
    throw NumericalFailure(name + ": OpenCV's solver failed (" + e.err + ")");
  }
  const cv::Matx33d& k = out.k;
  fit.fx = k(0, 0), fit.fy = k(1, 1), fit.cx = k(0, 2), fit.cy = k(1, 2);
  for (size_t i = 0; i < out.rvecs.size(); ++i) {
    const cv::Vec3d r(out.rvecs[i]), t(out.tvecs[i]);
    fit.poses.push_back({r[0], r[1], r[2], t[0], t[1], t[2]});
  }
  fit.params += 6 * static_cast<int>(views.size());
  bool finite = std::isfinite(fit.rms) && std::isfinite(fit.fx) && std::isfinite(fit.fy);
  for (double v : fit.dist) finite = finite && std::isfinite(v);
  if (!finite) throw NumericalFailure(name + ": OpenCV's solver returned non-finite parameters");
  return fit;
}

std::vector<Eigen::Vector2d> Project(const CameraFit& fit, int view,
                                     const std::vector<Eigen::Vector2d>& board) {
  std::vector<Eigen::Vector3d> points;
  for (const Eigen::Vector2d& b : board) points.emplace_back(b.x(), b.y(), 0.0);
  return ProjectWithPose(fit, fit.poses.at(static_cast<size_t>(view)), points);
}

std::vector<Eigen::Vector2d> ProjectWithPose(const CameraFit& fit,
                                             const std::array<double, 6>& pose,
                                             const std::vector<Eigen::Vector3d>& board) {
  std::vector<Eigen::Vector2d> out;
  if (board.empty()) return out;
  const cv::Vec3d r(pose[0], pose[1], pose[2]), t(pose[3], pose[4], pose[5]);
  const cv::Matx33d k(fit.fx, 0, fit.cx, 0, fit.fy, fit.cy, 0, 0, 1);
  const cv::Mat d(fit.dist, true);
  std::vector<cv::Point3d> object;
  for (const Eigen::Vector3d& b : board) object.emplace_back(b.x(), b.y(), b.z());
  std::vector<cv::Point2d> p;
  if (fit.model == model::ClassicalModel::kFisheye4) {
    cv::fisheye::projectPoints(object, p, r, t, k, d);
  } else {
    cv::projectPoints(object, r, t, k, d, p);
  }
  for (const cv::Point2d& q : p) out.emplace_back(q.x, q.y);
  return out;
}

std::vector<Eigen::Vector2d> Normalise(const CameraFit& fit,
                                       const std::vector<Eigen::Vector2d>& pixel) {
  std::vector<Eigen::Vector2d> out;
  if (pixel.empty()) return out;
  const cv::Matx33d k(fit.fx, 0, fit.cx, 0, fit.fy, fit.cy, 0, 0, 1);
  const cv::Mat d(fit.dist, true);
  std::vector<cv::Point2d> in, n;
  for (const Eigen::Vector2d& p : pixel) in.emplace_back(p.x(), p.y());
  if (fit.model == model::ClassicalModel::kFisheye4) {
    cv::fisheye::undistortPoints(in, n, k, d);
  } else {
    cv::undistortPoints(in, n, k, d);
  }
  for (const cv::Point2d& q : n) out.emplace_back(q.x, q.y);
  return out;
}

}  // namespace orthocal::classical
