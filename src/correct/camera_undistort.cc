#include "orthocal/correct/camera_undistort.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "orthocal/core/error.h"
#include "smooth_maps.h"

namespace orthocal::correct {
namespace {

// Rays further than this from the axis are left out of the new camera matrix.
constexpr double kMaxPinholeAngle = 80.0 * M_PI / 180.0;

// P at a fixed level, collapsed to two polynomials in u for Horner.
struct LensAtLevel {
  model::CoreProjection core;
  Poly2 x, y;
  LensAtLevel(const model::CameraModel& m, double level) : core(m.core) {
    auto collapse = [&](const PolynomialMap& map) {
      const double t = map.scaling().dims() > 2 ? map.scaling().ToUnit(2, level) : 0.0;
      return Collapse(map, t, -1);
    };
    x = collapse(m.forward[0].map);
    y = collapse(m.forward[1].map);
  }
  // The source pixel of the pinhole ray through output pixel (i, v), the output's frame turned by
  // `rotation` from the camera's (p_output = R p_camera).
  Eigen::Vector2d SourcePixel(const Eigen::Matrix3d& k, const Eigen::Matrix3d& rotation, double i,
                              double v) const {
    const Eigen::Vector3d ray =
        rotation.transpose() *
        Eigen::Vector3d((i - k(0, 2)) / k(0, 0) - k(0, 1) * (v - k(1, 2)) / (k(0, 0) * k(1, 1)),
                        (v - k(1, 2)) / k(1, 1), 1.0);
    const Eigen::Vector2d u = model::CoreFromPoint(core, ray);
    return Eigen::Vector2d(Evaluate(x, u.x(), u.y()), Evaluate(y, u.x(), u.y()));
  }
};

}  // namespace

Eigen::Matrix3d OptimalNewCameraMatrix(const model::CameraModel& m, double alpha, cv::Size size,
                                       double level) {
  if (!(alpha >= 0 && alpha <= 1)) throw InputError("alpha must be between 0 and 1");
  const double max_tan = std::tan(kMaxPinholeAngle);
  // The border of the source frame, on the pinhole plane: 64 points a side, corners included.
  const int n = 64;
  const double w = m.width - 1.0, h = m.height - 1.0;
  std::vector<Eigen::Vector2d> sides[4];  // left, right, top, bottom
  cv::parallel_for_(cv::Range(0, 4), [&](const cv::Range& range) {
    for (int s = range.start; s < range.end; ++s) {
      for (int k = 0; k <= n; ++k) {
        const double t = static_cast<double>(k) / n;
        const Eigen::Vector2d pixels[4] = {{0, t * h}, {w, t * h}, {t * w, 0}, {t * w, h}};
        const auto ray = m.Unproject(pixels[s], level);
        if (!ray || !(ray->z() > 0)) continue;
        const Eigen::Vector2d p = ray->head<2>() / ray->z();
        if (p.norm() <= max_tan) sides[s].push_back(p);
      }
    }
  });
  for (int s = 0; s < 4; ++s) {
    if (sides[s].size() < 3) {
      throw InputError(
          m.source +
          ": too little of the frame's border unprojects to rays within 80 degrees of the axis "
          "to place a pinhole image (is this a lens wider than 160 degrees?)");
    }
  }
  const double inf = std::numeric_limits<double>::infinity();
  Eigen::Vector4d inner(-inf, inf, -inf, inf), outer(inf, -inf, inf, -inf);  // x0, x1, y0, y1
  for (const Eigen::Vector2d& p : sides[0]) inner[0] = std::max(inner[0], p.x());
  for (const Eigen::Vector2d& p : sides[1]) inner[1] = std::min(inner[1], p.x());
  for (const Eigen::Vector2d& p : sides[2]) inner[2] = std::max(inner[2], p.y());
  for (const Eigen::Vector2d& p : sides[3]) inner[3] = std::min(inner[3], p.y());
  for (const auto& side : sides) {
    for (const Eigen::Vector2d& p : side) {
      outer << std::min(outer[0], p.x()), std::max(outer[1], p.x()), std::min(outer[2], p.y()),
          std::max(outer[3], p.y());
    }
  }
  if (!(inner[1] > inner[0] && inner[3] > inner[2])) {
    throw InputError(m.source +
                     ": the unprojected frame border does not enclose a rectangle; try --alpha 1");
  }
  // K of a rectangle on the pinhole plane spread over the output's pixel centres.
  auto k_of = [&](const Eigen::Vector4d& r) {
    Eigen::Matrix3d k = Eigen::Matrix3d::Identity();
    k(0, 0) = (size.width - 1.0) / (r[1] - r[0]);
    k(1, 1) = (size.height - 1.0) / (r[3] - r[2]);
    k(0, 2) = -k(0, 0) * r[0];
    k(1, 2) = -k(1, 1) * r[2];
    return k;
  };
  return (1.0 - alpha) * k_of(inner) + alpha * k_of(outer);
}

CameraUndistorter::CameraUndistorter(const model::CameraModel& model,
                                     const CameraUndistortOptions& options)
    : model_(model), options_(options) {
  level_ = options.level.value_or(model.DefaultLevel());
  if (!model.levels.empty() && (!std::isfinite(level_) || level_ < model.levels.front() - 1e-9 ||
                                level_ > model.levels.back() + 1e-9)) {
    throw InputError("level " + std::to_string(level_) + " is outside the calibrated levels [" +
                     std::to_string(model.levels.front()) + ", " +
                     std::to_string(model.levels.back()) + "]");
  }
  if (!std::isfinite(options.fill)) throw InputError("the fill value must be finite");
  size_ = options.size.value_or(cv::Size(model.width, model.height));
  if (size_.width < 4 || size_.height < 4 || size_.width > 20000 || size_.height > 20000) {
    throw InputError("the output size " + std::to_string(size_.width) + "x" +
                     std::to_string(size_.height) + " is not between 4x4 and 20000x20000");
  }
  if (options.photometric && !model.photometry) {
    throw InputError(model.source +
                     ": this camera model has no photometry over the frame (calibrate it from "
                     "captures with flats at two levels or more); --photometric cannot be applied");
  }
  k_ = options.camera_matrix ? *options.camera_matrix
                             : OptimalNewCameraMatrix(model, options.alpha, size_, level_);
  // The covered source pixels: the used views' hulls, filled once on the source frame.
  cv::Mat hulls;
  if (options.coverage || options.fill_uncovered)
    hulls = cv::Mat::zeros(model.height, model.width, CV_8UC1);
  constexpr int kShift = 4;
  for (const model::CameraView& view : model.views) {
    if (hulls.empty() || view.excluded || view.hull.size() < 3) continue;
    std::vector<cv::Point> polygon;
    for (const Eigen::Vector2d& p : view.hull) {
      polygon.emplace_back(static_cast<int>(std::lround(p.x() * (1 << kShift))),
                           static_cast<int>(std::lround(p.y() * (1 << kShift))));
    }
    cv::fillConvexPoly(hulls, polygon, cv::Scalar(255), cv::LINE_8, kShift);
  }
  const LensAtLevel lens(model_, level_);
  const MaskCounts counts = BuildSmoothMaps(
      size_, [&](int i, int v) { return lens.SourcePixel(k_, options.rotation, i, v); },
      [&](int) { return std::make_pair(0, size_.width - 1); }, options.float_maps, &map_x_, &map_y_,
      hulls.empty() ? nullptr : &covered_, &fixed_xy_, &fixed_frac_,
      hulls.empty() ? nullptr : &hulls);
  outside_frame_ = counts.off_frame;
  uncovered_ = counts.masked;
  if (options.photometric) {
    level_maps_ = BuildLevelMaps(model.photometry->level.map, fixed_xy_, fixed_frac_);
    photometric_mask_ =
        options.fill_uncovered ? covered_ : cv::Mat(size_, CV_8UC1, cv::Scalar(255));
  }
}

cv::Mat CameraUndistorter::Apply(const cv::Mat& image, ApplyReport* report) const {
  CheckImage(image, model_.width, model_.height);
  if (options_.photometric) {
    const int bits = image.depth() == CV_16U ? 16 : 8;
    if (bits != model_.bit_depth) {
      throw InputError(
          "the image is " + std::to_string(bits) + "-bit but the calibration's intensities are " +
          std::to_string(model_.bit_depth) + "-bit; photometric correction needs the same scale");
    }
    int outside_intensity = 0;
    const model::FramePhotometry& p = *model_.photometry;
    cv::Mat out =
        ApplyLevelMaps(image, fixed_xy_, fixed_frac_, photometric_mask_, level_maps_,
                       p.intensity_min, p.intensity_max, options_.fill, &outside_intensity);
    if (report) {
      report->outside_domain = outside_frame_ + uncovered_;
      report->outside_intensity = outside_intensity;
    }
    return out;
  }
  cv::Mat out;
  cv::remap(image, out, fixed_xy_, fixed_frac_, cv::INTER_LINEAR, cv::BORDER_CONSTANT,
            cv::Scalar::all(options_.fill));
  if (options_.fill_uncovered && uncovered_ > 0)
    out.setTo(cv::Scalar::all(options_.fill), ~covered_);
  if (report) {
    report->outside_domain = outside_frame_ + uncovered_;
    report->outside_intensity = 0;
  }
  return out;
}

void CameraModelMapsDirect(const model::CameraModel& model, const Eigen::Matrix3d& k, double level,
                           cv::Size size, cv::Mat* map_x, cv::Mat* map_y) {
  map_x->create(size, CV_32FC1);
  map_y->create(size, CV_32FC1);
  for (int v = 0; v < size.height; ++v) {
    for (int i = 0; i < size.width; ++i) {
      const Eigen::Vector3d ray((i - k(0, 2)) / k(0, 0), (v - k(1, 2)) / k(1, 1), 1.0);
      const Eigen::Vector2d s = model.Forward(model::CoreFromPoint(model.core, ray), level);
      map_x->ptr<float>(v)[i] = static_cast<float>(s.x());
      map_y->ptr<float>(v)[i] = static_cast<float>(s.y());
    }
  }
}

}  // namespace orthocal::correct
