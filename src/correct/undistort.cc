#include "orthocal/correct/undistort.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstring>
#include <functional>
#include <limits>
#include <type_traits>
#include <utility>
#include <vector>

#include <Eigen/Dense>
#include <opencv2/imgproc.hpp>

#include "orthocal/core/error.h"
#include "smooth_maps.h"

namespace orthocal::correct {

// The terms of `map` whose third exponent is `power`, weighted by nothing (power ≥ 0), or every
// term weighted by t3^e3 (power < 0). A 2-input map has no third axis.
Poly2 Collapse(const PolynomialMap& map, double t3, int power) {
  const ExponentSet& e = map.exponents();
  Poly2 p;
  p.n1 = e.max_degrees()[0];
  p.n2 = e.max_degrees()[1];
  p.a.assign((p.n1 + 1) * (p.n2 + 1), 0.0);
  p.c1 = map.scaling().center()[0], p.h1 = map.scaling().half_range()[0];
  p.c2 = map.scaling().center()[1], p.h2 = map.scaling().half_range()[1];
  for (int t = 0; t < e.size(); ++t) {
    const int k = e.dims() > 2 ? e.exponent(t, 2) : 0;
    double w = 1.0;
    if (power >= 0) {
      if (k != power) continue;
    } else {
      w = std::pow(t3, k);
    }
    p.a[e.exponent(t, 0) + (p.n1 + 1) * e.exponent(t, 1)] += w * map.coefficients()(t, 0);
  }
  return p;
}

double Evaluate(const Poly2& p, double x1, double x2) {
  const double t1 = (x1 - p.c1) / p.h1, t2 = (x2 - p.c2) / p.h2;
  double out = 0;
  for (int j = p.n2; j >= 0; --j) {
    double row = 0;
    for (int i = p.n1; i >= 0; --i) row = row * t1 + p.at(i, j);
    out = out * t2 + row;
  }
  return out;
}

namespace {

using Poly1 = std::vector<double>;  // coefficients, low to high

double Scaled(const model::PlaneModel& m, int component, double level) {
  const AxisScaling& s = m.forward[component].map.scaling();
  return s.dims() > 2 ? s.ToUnit(2, level) : 0.0;
}

}  // namespace

Undistorter::Undistorter(const model::PlaneModel& model, const UndistortOptions& options)
    : model_(model), options_(options) {
  level_ = options.level ? *options.level : model.levels.back();
  if (!std::isfinite(level_) || level_ < 0) throw InputError("level must be a finite level ≥ 0");
  if (level_ < model.levels.front() - 1e-9 || level_ > model.levels.back() + 1e-9) {
    throw InputError("level " + std::to_string(level_) + " is outside the calibrated levels [" +
                     std::to_string(model.levels.front()) + ", " +
                     std::to_string(model.levels.back()) + "]");
  }
  if (!(options.margin >= 0) || options.margin > 1)
    throw InputError("margin must be between 0 and 1");
  if (options.photometric && !model.has_level_inverse()) {
    throw InputError(
        model.source +
        ": this calibration has no level inverse (it needs an intensity and two levels, "
        "or flats with a dark frame); --photometric cannot be applied");
  }
  for (int c = 0; c < 2; ++c) {
    const ExponentSet& e = model.forward[c].map.exponents();
    iterate_level_ =
        iterate_level_ || (options.photometric && e.dims() > 2 && e.max_degrees()[2] > 0);
  }
  switch (options.geometry) {
    case Geometry::kCamera:
      BuildCameraMaps();
      break;
    case Geometry::kPlane:
      BuildPlaneMaps();
      break;
    case Geometry::kNone:
      BuildIdentityMaps();
      break;
  }
  outside_ = static_cast<int>(inside_.total()) - cv::countNonZero(inside_);
  if (fixed_xy_.empty()) cv::convertMaps(map_x_, map_y_, fixed_xy_, fixed_frac_, CV_16SC2);
  if (options.photometric) BuildPhotometricMaps();
}

void Undistorter::BuildCameraMaps() {
  const int width = model_.width, height = model_.height;
  size_ = {width, height};
  const Poly2 px = Collapse(model_.forward[0].map, Scaled(model_, 0, level_), -1);
  const Poly2 py = Collapse(model_.forward[1].map, Scaled(model_, 1, level_), -1);
  const Eigen::Matrix3d hinv = model_.board_to_pixel.inverse();
  const double limit = 1.0 + 2.0 * options_.margin;
  // The domain in the scaling of pixel_x: t = (board − c)/h within ±limit, in front of the plane
  // (the side of it the image centre sees).
  const double sign =
      (hinv.row(2).dot(Eigen::Vector3d(0.5 * width, 0.5 * height, 1.0)) > 0) ? 1.0 : -1.0;
  // The calibrated pixels of a row: the board box maps to a convex quadrilateral, so they are one
  // interval [first, last], where five linear conditions in i hold (in front of the plane, and
  // |t1|, |t2| ≤ limit, multiplied through by the positive w).
  auto interval = [&](int v) {
    const double x0 = (hinv(0, 1) * v + hinv(0, 2)) * sign,
                 y0 = (hinv(1, 1) * v + hinv(1, 2)) * sign;
    const double w0 = (hinv(2, 1) * v + hinv(2, 2)) * sign;
    const double xi = hinv(0, 0) * sign, yi = hinv(1, 0) * sign, wi = hinv(2, 0) * sign;
    double lower = 0, upper = width - 1;
    auto require = [&](double a, double b) {  // a + b·i ≤ 0
      if (b > 0)
        upper = std::min(upper, -a / b);
      else if (b < 0)
        lower = std::max(lower, -a / b);
      else if (a > 0)
        upper = -1;
    };
    require(1e-12 - w0, -wi);  // w > 0
    const double l1 = limit * px.h1, l2 = limit * px.h2;
    require((x0 - px.c1 * w0) - l1 * w0, (xi - px.c1 * wi) - l1 * wi);
    require(-(x0 - px.c1 * w0) - l1 * w0, -(xi - px.c1 * wi) - l1 * wi);
    require((y0 - px.c2 * w0) - l2 * w0, (yi - px.c2 * wi) - l2 * wi);
    require(-(y0 - px.c2 * w0) - l2 * w0, -(yi - px.c2 * wi) - l2 * wi);
    return std::make_pair(static_cast<int>(std::ceil(lower)), static_cast<int>(std::floor(upper)));
  };
  BuildSmoothMaps(
      size_,
      [&](int i, int v) {
        const Eigen::Vector3d b = hinv * Eigen::Vector3d(i, v, 1.0);
        return Eigen::Vector2d(Evaluate(px, b.x() / b.z(), b.y() / b.z()),
                               Evaluate(py, b.x() / b.z(), b.y() / b.z()));
      },
      interval, options_.float_maps, &map_x_, &map_y_, &inside_, &fixed_xy_, &fixed_frac_);
}

void Undistorter::BuildPlaneMaps() {
  const Poly2 px = Collapse(model_.forward[0].map, Scaled(model_, 0, level_), -1);
  const Poly2 py = Collapse(model_.forward[1].map, Scaled(model_, 1, level_), -1);
  const Eigen::Vector2d span = model_.board_max - model_.board_min;
  const Eigen::Vector2d lo = model_.board_min - options_.margin * span,
                        hi = model_.board_max + options_.margin * span;
  plane_scale_ = options_.plane_scale;
  if (plane_scale_ <= 0) {
    // About the image's own resolution: the box's area in pixels over its area on the board.
    const double bx[4] = {model_.board_min.x(), model_.board_max.x(), model_.board_max.x(),
                          model_.board_min.x()};
    const double by[4] = {model_.board_min.y(), model_.board_min.y(), model_.board_max.y(),
                          model_.board_max.y()};
    double area = 0;
    for (int k = 0; k < 4; ++k) {
      const int n = (k + 1) % 4;
      const double xk = Evaluate(px, bx[k], by[k]), yk = Evaluate(py, bx[k], by[k]);
      const double xn = Evaluate(px, bx[n], by[n]), yn = Evaluate(py, bx[n], by[n]);
      area += xk * yn - xn * yk;
    }
    plane_scale_ = std::sqrt(std::abs(0.5 * area) / (span.x() * span.y()));
  }
  if (!std::isfinite(plane_scale_) || plane_scale_ <= 0)
    throw InputError("plane scale must be a positive number of px per board unit");
  const int width = static_cast<int>(std::ceil((hi.x() - lo.x()) * plane_scale_)) + 1;
  const int height = static_cast<int>(std::ceil((hi.y() - lo.y()) * plane_scale_)) + 1;
  if (width > 20000 || height > 20000) {
    throw InputError("plane scale " + std::to_string(plane_scale_) + " gives a " +
                     std::to_string(width) + "x" + std::to_string(height) +
                     " orthophoto; choose fewer px per board unit");
  }
  size_ = {width, height};
  map_x_.create(size_, CV_32FC1);
  map_y_.create(size_, CV_32FC1);
  inside_ = cv::Mat(size_, CV_8UC1, cv::Scalar(255));
  std::vector<double> t(width), ax(width), ay(width);
  for (int v = 0; v < height; ++v) {
    const double by = hi.y() - v / plane_scale_;  // board y up
    // Collapse board y: c_i = Σ_j a_ij t2^j, then Horner in t1 along the row.
    auto collapse_row = [&](const Poly2& p) {
      const double t2 = (by - p.c2) / p.h2;
      Poly1 c(p.n1 + 1, 0.0);
      for (int i = 0; i <= p.n1; ++i) {
        for (int j = p.n2; j >= 0; --j) c[i] = c[i] * t2 + p.at(i, j);
      }
      return c;
    };
    const Poly1 cx = collapse_row(px), cy = collapse_row(py);
    for (int i = 0; i < width; ++i) t[i] = (lo.x() + i / plane_scale_ - px.c1) / px.h1;
    std::fill(ax.begin(), ax.end(), cx[px.n1]);
    std::fill(ay.begin(), ay.end(), cy[py.n1]);
    for (int k = px.n1 - 1; k >= 0; --k) {
      for (int i = 0; i < width; ++i) ax[i] = ax[i] * t[i] + cx[k];
    }
    for (int k = py.n1 - 1; k >= 0; --k) {
      for (int i = 0; i < width; ++i) ay[i] = ay[i] * t[i] + cy[k];
    }
    float* mx = map_x_.ptr<float>(v);
    float* my = map_y_.ptr<float>(v);
    for (int i = 0; i < width; ++i) {
      mx[i] = static_cast<float>(ax[i]);
      my[i] = static_cast<float>(ay[i]);
    }
  }
}

void Undistorter::BuildIdentityMaps() {
  size_ = {model_.width, model_.height};
  map_x_.create(size_, CV_32FC1);
  map_y_.create(size_, CV_32FC1);
  for (int v = 0; v < size_.height; ++v) {
    float* mx = map_x_.ptr<float>(v);
    float* my = map_y_.ptr<float>(v);
    for (int i = 0; i < size_.width; ++i)
      mx[i] = static_cast<float>(i), my[i] = static_cast<float>(v);
  }
  // The domain: the corners' box (widened by the margin) mapped forward into the image, its
  // boundary traced densely. (Not the inverse map's verdict per pixel: far from the board the
  // inverse polynomial extrapolates, and can fold back into the box.)
  const Poly2 px = Collapse(model_.forward[0].map, Scaled(model_, 0, level_), -1);
  const Poly2 py = Collapse(model_.forward[1].map, Scaled(model_, 1, level_), -1);
  const Eigen::Vector2d span = model_.board_max - model_.board_min;
  const Eigen::Vector2d lo = model_.board_min - options_.margin * span,
                        hi = model_.board_max + options_.margin * span;
  const int per_side = 256;
  std::vector<cv::Point> boundary;
  const Eigen::Vector2d corners[5] = {
      {lo.x(), lo.y()}, {hi.x(), lo.y()}, {hi.x(), hi.y()}, {lo.x(), hi.y()}, {lo.x(), lo.y()}};
  constexpr int kShift = 4;  // fillPoly's subpixel bits
  for (int side = 0; side < 4; ++side) {
    for (int k = 0; k < per_side; ++k) {
      const Eigen::Vector2d b =
          corners[side] + (corners[side + 1] - corners[side]) * (k / static_cast<double>(per_side));
      boundary.emplace_back(
          static_cast<int>(std::lround(Evaluate(px, b.x(), b.y()) * (1 << kShift))),
          static_cast<int>(std::lround(Evaluate(py, b.x(), b.y()) * (1 << kShift))));
    }
  }
  inside_ = cv::Mat::zeros(size_, CV_8UC1);
  cv::fillPoly(inside_, std::vector<std::vector<cv::Point>>{boundary}, cv::Scalar(255), cv::LINE_8,
               kShift);
}

LevelMaps BuildLevelMaps(const PolynomialMap& level_map, const cv::Mat& fixed_xy,
                         const cv::Mat& fixed_frac) {
  LevelMaps out;
  const AxisScaling& s = level_map.scaling();
  out.intensity_center = s.center()[2];
  out.intensity_half_range = s.half_range()[2];
  const int degree = level_map.exponents().max_degrees()[2];
  std::vector<Poly2> parts;
  for (int k = 0; k <= degree; ++k) parts.push_back(Collapse(level_map, 0.0, k));
  const cv::Size size = fixed_xy.size();
  out.coefficients.assign(degree + 1, cv::Mat());
  for (int k = 0; k <= degree; ++k) out.coefficients[k].create(size, CV_32FC1);
  // Per output pixel, at its source pixel: powers of t1 and t2 once, then every part.
  const Poly2& p0 = parts[0];
  cv::parallel_for_(cv::Range(0, size.height), [&](const cv::Range& range) {
    std::vector<double> pow1(p0.n1 + 1), pow2(p0.n2 + 1);
    for (int v = range.start; v < range.end; ++v) {
      // The source pixel from remap's fixed-point maps, to 1/32 px: ample for the level's slow
      // variation over the image.
      const short* xy = fixed_xy.ptr<short>(v);
      const ushort* frac = fixed_frac.ptr<ushort>(v);
      for (int i = 0; i < size.width; ++i) {
        const double sx = xy[2 * i] + (frac[i] & (cv::INTER_TAB_SIZE - 1)) /
                                          static_cast<double>(cv::INTER_TAB_SIZE);
        const double sy =
            xy[2 * i + 1] + (frac[i] >> cv::INTER_BITS) / static_cast<double>(cv::INTER_TAB_SIZE);
        const double t1 = (sx - p0.c1) / p0.h1, t2 = (sy - p0.c2) / p0.h2;
        pow1[0] = pow2[0] = 1.0;
        for (int a = 1; a <= p0.n1; ++a) pow1[a] = pow1[a - 1] * t1;
        for (int b = 1; b <= p0.n2; ++b) pow2[b] = pow2[b - 1] * t2;
        for (int k = 0; k <= degree; ++k) {
          const Poly2& p = parts[k];
          double sum = 0;
          for (int b = 0; b <= p.n2; ++b) {
            double row = 0;
            for (int a = 0; a <= p.n1; ++a) row += p.at(a, b) * pow1[a];
            sum += row * pow2[b];
          }
          out.coefficients[k].ptr<float>(v)[i] = static_cast<float>(sum);
        }
      }
    }
  });
  return out;
}

cv::Mat ApplyLevelMaps(const cv::Mat& image, const cv::Mat& fixed_xy, const cv::Mat& fixed_frac,
                       const cv::Mat& inside, const LevelMaps& maps, double intensity_min,
                       double intensity_max, double fill, int* outside_intensity) {
  const cv::Size size = fixed_xy.size();
  // One pass per row: remap's bilinear sample at the fixed-point source position (1/32 px, as
  // cv::remap), in float so that no precision is lost to rounding, then the Horner in intensity.
  const int channels = image.channels();
  cv::Mat out(size, CV_32FC(channels));
  // Noise puts a bright pixel a little above the brightest calibrated white: 5 % of the range
  // beyond either end is evaluated, further is outside.
  const double tolerance = 0.05 * (intensity_max - intensity_min);
  const float lo = static_cast<float>(intensity_min - tolerance);
  const float hi = static_cast<float>(intensity_max + tolerance);
  const float scale = static_cast<float>(1.0 / maps.intensity_half_range);
  const float offset = static_cast<float>(-maps.intensity_center / maps.intensity_half_range);
  const float fill_value = static_cast<float>(fill);
  const int degree = static_cast<int>(maps.coefficients.size()) - 1;
  float weights[cv::INTER_TAB_SIZE * cv::INTER_TAB_SIZE][4];
  for (int fy = 0; fy < cv::INTER_TAB_SIZE; ++fy) {
    for (int fx = 0; fx < cv::INTER_TAB_SIZE; ++fx) {
      const float ax = fx / static_cast<float>(cv::INTER_TAB_SIZE),
                  ay = fy / static_cast<float>(cv::INTER_TAB_SIZE);
      float* w = weights[fy * cv::INTER_TAB_SIZE + fx];
      w[0] = (1 - ax) * (1 - ay), w[1] = ax * (1 - ay), w[2] = (1 - ax) * ay, w[3] = ax * ay;
    }
  }
  std::atomic<int> outside_total{0};
  auto run = [&](const auto* pixels) {
    using T = std::remove_const_t<std::remove_pointer_t<decltype(pixels)>>;
    const size_t step = image.step1();
    cv::parallel_for_(cv::Range(0, size.height), [&](const cv::Range& range) {
      int outside = 0;
      std::vector<const float*> c(degree + 1);
      for (int v = range.start; v < range.end; ++v) {
        const short* xy = fixed_xy.ptr<short>(v);
        const ushort* frac = fixed_frac.ptr<ushort>(v);
        const uchar* mask = inside.ptr<uchar>(v);
        float* o = out.ptr<float>(v);
        for (int k = 0; k <= degree; ++k) c[k] = maps.coefficients[k].ptr<float>(v);
        for (int i = 0; i < size.width; ++i) {
          const int x = xy[2 * i], y = xy[2 * i + 1];
          const bool in = mask[i] && x >= 0 && y >= 0 && x + 1 < image.cols && y + 1 < image.rows;
          if (!in) {
            for (int ch = 0; ch < channels; ++ch) o[i * channels + ch] = fill_value;
            continue;
          }
          const float* w = weights[frac[i]];
          const T* p0 = pixels + static_cast<size_t>(y) * step + static_cast<size_t>(x) * channels;
          const T* p1 = p0 + step;
          for (int ch = 0; ch < channels; ++ch) {
            const float value =
                w[0] * p0[ch] + w[1] * p0[ch + channels] + w[2] * p1[ch] + w[3] * p1[ch + channels];
            const float t = value * scale + offset;
            float level = c[degree][i];
            for (int k = degree - 1; k >= 0; --k) level = level * t + c[k][i];
            const bool in_range = value >= lo && value <= hi;
            outside += !in_range;
            o[i * channels + ch] = in_range ? level : fill_value;
          }
        }
      }
      outside_total += outside;
    });
  };
  if (image.depth() == CV_8U)
    run(image.ptr<uchar>());
  else
    run(image.ptr<uint16_t>());
  if (outside_intensity) *outside_intensity = outside_total;
  return out;
}

void Undistorter::BuildPhotometricMaps() {
  level_maps_ = BuildLevelMaps(model_.inverse[2].map, fixed_xy_, fixed_frac_);
}

cv::Mat Undistorter::Apply(const cv::Mat& image, ApplyReport* report) const {
  CheckImage(image, model_.width, model_.height);
  ApplyReport r;
  r.outside_domain = outside_;
  if (!options_.photometric) {
    cv::Mat out;
    cv::remap(image, out, fixed_xy_, fixed_frac_, cv::INTER_LINEAR, cv::BORDER_CONSTANT,
              cv::Scalar::all(options_.fill));
    if (outside_ > 0) out.setTo(cv::Scalar::all(options_.fill), ~inside_);
    if (report) *report = r;
    return out;
  }
  const int bits = image.depth() == CV_16U ? 16 : 8;
  if (bits != model_.bit_depth) {
    throw InputError(
        "the image is " + std::to_string(bits) + "-bit but the calibration's intensities are " +
        std::to_string(model_.bit_depth) + "-bit; photometric correction needs the same scale");
  }
  const int channels = image.channels();
  const float fill = static_cast<float>(options_.fill);
  int outside_intensity = 0;
  cv::Mat out =
      ApplyLevelMaps(image, fixed_xy_, fixed_frac_, inside_, level_maps_, model_.intensity_min,
                     model_.intensity_max, options_.fill, &outside_intensity);
  if (iterate_level_) {
    // The geometry depends on the level: refine each pixel's source and level together.
    const Eigen::Matrix3d hinv = model_.board_to_pixel.inverse();
    for (int v = 0; v < size_.height; ++v) {
      float* o = out.ptr<float>(v);
      for (int i = 0; i < size_.width; ++i) {
        if (!inside_.ptr<uchar>(v)[i] || o[i * channels] == fill) continue;
        double level = o[i * channels];
        Eigen::Vector3d y;
        for (int it = 0; it < 3; ++it) {
          // Source pixel at this level: the board point of the output pixel, mapped forward.
          Eigen::Vector2d board;
          if (options_.geometry == Geometry::kCamera) {
            const Eigen::Vector3d b = hinv * Eigen::Vector3d(i, v, 1.0);
            board = b.head(2) / b.z();
          } else if (options_.geometry == Geometry::kPlane) {
            const Eigen::Vector2d span = model_.board_max - model_.board_min;
            board = {model_.board_min.x() - options_.margin * span.x() + i / plane_scale_,
                     model_.board_max.y() + options_.margin * span.y() - v / plane_scale_};
          } else {
            break;
          }
          const Eigen::Vector3d z = model_.Forward(Eigen::Vector3d(board.x(), board.y(), level));
          const int x0 = static_cast<int>(std::floor(z.x())),
                    y0 = static_cast<int>(std::floor(z.y()));
          if (x0 < 0 || y0 < 0 || x0 + 1 >= image.cols || y0 + 1 >= image.rows) break;
          const double fx = z.x() - x0, fy = z.y() - y0;
          for (int ch = 0; ch < channels; ++ch) {
            auto at = [&](int yy, int xx) {
              return bits == 8 ? static_cast<double>(image.ptr<uchar>(yy)[xx * channels + ch])
                               : static_cast<double>(image.ptr<uint16_t>(yy)[xx * channels + ch]);
            };
            const double value = (1 - fy) * ((1 - fx) * at(y0, x0) + fx * at(y0, x0 + 1)) +
                                 fy * ((1 - fx) * at(y0 + 1, x0) + fx * at(y0 + 1, x0 + 1));
            y = Eigen::Vector3d(z.x(), z.y(), value);
            const double l = model_.Inverse(y)[2];
            if (ch == 0) level = l;
            o[i * channels + ch] = static_cast<float>(l);
          }
        }
      }
    }
  }
  r.outside_intensity = outside_intensity;
  if (report) *report = r;
  return out;
}

void CameraMapsDirect(const model::PlaneModel& model, double level, cv::Mat* map_x,
                      cv::Mat* map_y) {
  map_x->create(model.height, model.width, CV_32FC1);
  map_y->create(model.height, model.width, CV_32FC1);
  const Eigen::Matrix3d hinv = model.board_to_pixel.inverse();
  for (int v = 0; v < model.height; ++v) {
    for (int i = 0; i < model.width; ++i) {
      const Eigen::Vector3d b = hinv * Eigen::Vector3d(i, v, 1.0);
      const Eigen::Vector3d z = model.Forward(Eigen::Vector3d(b.x() / b.z(), b.y() / b.z(), level));
      map_x->ptr<float>(v)[i] = static_cast<float>(z.x());
      map_y->ptr<float>(v)[i] = static_cast<float>(z.y());
    }
  }
}

}  // namespace orthocal::correct
