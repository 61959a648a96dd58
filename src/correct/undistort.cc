#include "orthocal/correct/undistort.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include <Eigen/Dense>
#include <opencv2/imgproc.hpp>

#include "orthocal/core/error.h"

namespace orthocal::correct {
namespace {

// A polynomial in the first two (scaled) inputs of a component, its third input fixed:
// p(t1, t2) = Σ a[i + (n1+1)·j] t1^i t2^j.
struct Poly2 {
  int n1 = 0, n2 = 0;
  std::vector<double> a;
  double c1 = 0, h1 = 1, c2 = 0, h2 = 1;
  double at(int i, int j) const { return a[i + (n1 + 1) * j]; }
};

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

using Poly1 = std::vector<double>;  // coefficients, low to high

Poly1 Multiply(const Poly1& a, const Poly1& b) {
  Poly1 c(a.size() + b.size() - 1, 0.0);
  for (size_t i = 0; i < a.size(); ++i) {
    for (size_t j = 0; j < b.size(); ++j) c[i + j] += a[i] * b[j];
  }
  return c;
}

// Powers 0..n of the linear polynomial (slope·u + intercept).
std::vector<Poly1> Powers(double slope, double intercept, int n) {
  std::vector<Poly1> out(n + 1);
  out[0] = {1.0};
  for (int k = 1; k <= n; ++k) out[k] = Multiply(out[k - 1], {intercept, slope});
  return out;
}

double Scaled(const calib::CalibrationModel& m, int component, double level) {
  const AxisScaling& s = m.forward[component].map.scaling();
  return s.dims() > 2 ? s.ToUnit(2, level) : 0.0;
}

// w^n by squaring.
inline double IntPower(double w, int n) {
  double r = 1.0;
  while (n > 0) {
    if (n & 1) r *= w;
    w *= w;
    n >>= 1;
  }
  return r;
}

}  // namespace

Undistorter::Undistorter(const calib::CalibrationModel& model, const UndistortOptions& options)
    : model_(model), options_(options) {
  level_ = options.level ? *options.level : model.levels.back();
  if (!std::isfinite(level_) || level_ < 0) throw InputError("--level must be a finite level ≥ 0");
  const double span = model.level_max - model.level_min;
  if (level_ < model.levels.front() - 1e-9 - 0.0 * span || level_ > model.levels.back() + 1e-9) {
    throw InputError("--level " + std::to_string(level_) + " is outside the calibrated levels [" +
                     std::to_string(model.levels.front()) + ", " + std::to_string(model.levels.back()) + "]");
  }
  if (!(options.margin >= 0) || options.margin > 1) throw InputError("--margin must be between 0 and 1");
  if (options.photometric && !model.has_level_inverse()) {
    throw InputError(model.source + ": this calibration has no level inverse (it needs an intensity and two levels, "
                     "or flats with a dark frame); --photometric cannot be applied");
  }
  for (int c = 0; c < 2; ++c) {
    const ExponentSet& e = model.forward[c].map.exponents();
    iterate_level_ = iterate_level_ || (options.photometric && e.dims() > 2 && e.max_degrees()[2] > 0);
  }
  switch (options.geometry) {
    case Geometry::kCamera: BuildCameraMaps(); break;
    case Geometry::kPlane: BuildPlaneMaps(); break;
    case Geometry::kNone: BuildIdentityMaps(); break;
  }
  outside_ = static_cast<int>(inside_.total()) - cv::countNonZero(inside_);
  cv::convertMaps(map_x_, map_y_, fixed_xy_, fixed_frac_, CV_16SC2);
  if (options.photometric) BuildPhotometricMaps();
}

void Undistorter::BuildCameraMaps() {
  const int width = model_.width, height = model_.height;
  size_ = {width, height};
  map_x_.create(size_, CV_32FC1);
  map_y_.create(size_, CV_32FC1);
  inside_.create(size_, CV_8UC1);
  const Poly2 px = Collapse(model_.forward[0].map, Scaled(model_, 0, level_), -1);
  const Poly2 py = Collapse(model_.forward[1].map, Scaled(model_, 1, level_), -1);
  const int degree = std::max(px.n1 + px.n2, py.n1 + py.n2);
  const Eigen::Matrix3d hinv = model_.board_to_pixel.inverse();
  const double cu = 0.5 * (width - 1), hu = std::max(1.0, 0.5 * (width - 1));
  const double limit = 1.0 + 2.0 * options_.margin;
  std::vector<double> u(width), w(width), ax(width), ay(width);
  // Along row v: with u = cu + hu·s, board x = (X(s), Y(s)) / Wh(s), all linear in s. Both
  // components use the same board scaling (the corners' box), so t1 = (A1·s + B1)/w and
  // t2 = (A2·s + B2)/w, with w = Wh normalised to 1 at the row's centre.
  for (int i = 0; i < width; ++i) u[i] = (i - cu) / hu;
  for (int v = 0; v < height; ++v) {
    const double wh_slope = hinv(2, 0) * hu, wh_mid = hinv(2, 0) * cu + hinv(2, 1) * v + hinv(2, 2);
    const double x_slope = hinv(0, 0) * hu, x_mid = hinv(0, 0) * cu + hinv(0, 1) * v + hinv(0, 2);
    const double y_slope = hinv(1, 0) * hu, y_mid = hinv(1, 0) * cu + hinv(1, 1) * v + hinv(1, 2);
    const double z = std::abs(wh_mid) > 1e-300 ? wh_mid : 1e-300;
    const double wa = wh_slope / z, wb = wh_mid / z;
    const std::vector<Poly1> pw = Powers(wa, wb, degree);
    // t1 = (A1·s + B1)/w and t2 = (A2·s + B2)/w in the component's own scaling.
    auto line1 = [&](const Poly2& p) {
      return std::make_pair((x_slope - p.c1 * wh_slope) / (p.h1 * z), (x_mid - p.c1 * wh_mid) / (p.h1 * z));
    };
    auto line2 = [&](const Poly2& p) {
      return std::make_pair((y_slope - p.c2 * wh_slope) / (p.h2 * z), (y_mid - p.c2 * wh_mid) / (p.h2 * z));
    };
    const auto [a1, b1] = line1(px);
    const auto [a2, b2] = line2(px);
    auto row_polynomial = [&](const Poly2& p) {
      const auto [pa1, pb1] = line1(p);
      const auto [pa2, pb2] = line2(p);
      const std::vector<Poly1> p1 = Powers(pa1, pb1, degree), p2 = Powers(pa2, pb2, degree);
      Poly1 n(degree + 1, 0.0);
      for (int j = 0; j <= p.n2; ++j) {
        for (int i = 0; i <= p.n1; ++i) {
          if (p.at(i, j) == 0.0) continue;
          const Poly1 term = Multiply(Multiply(p1[i], p2[j]), pw[degree - i - j]);
          for (size_t k = 0; k < term.size(); ++k) n[k] += p.at(i, j) * term[k];
        }
      }
      return n;
    };
    const Poly1 nx = row_polynomial(px), ny = row_polynomial(py);
    // Horner along the row, term by term across the row (so that the loops vectorise).
    std::fill(ax.begin(), ax.end(), nx[degree]);
    std::fill(ay.begin(), ay.end(), ny[degree]);
    for (int k = degree - 1; k >= 0; --k) {
      const double cx = nx[k], cy = ny[k];
      for (int i = 0; i < width; ++i) {
        ax[i] = ax[i] * u[i] + cx;
        ay[i] = ay[i] * u[i] + cy;
      }
    }
    float* mx = map_x_.ptr<float>(v);
    float* my = map_y_.ptr<float>(v);
    uchar* in = inside_.ptr<uchar>(v);
    for (int i = 0; i < width; ++i) {
      const double wi = wa * u[i] + wb;
      w[i] = wi;
      const double inv = 1.0 / IntPower(wi, degree);
      mx[i] = static_cast<float>(ax[i] * inv);
      my[i] = static_cast<float>(ay[i] * inv);
    }
    for (int i = 0; i < width; ++i) {
      // On the row centre's side of the horizon (w is 1 there), and inside the box.
      const double t1 = (a1 * u[i] + b1) / w[i], t2 = (a2 * u[i] + b2) / w[i];
      const bool front = w[i] > 1e-9;
      in[i] = front && std::abs(t1) <= limit && std::abs(t2) <= limit ? 255 : 0;
      if (!in[i]) mx[i] = my[i] = -1.0f;
    }
  }
}

void Undistorter::BuildPlaneMaps() {
  const Poly2 px = Collapse(model_.forward[0].map, Scaled(model_, 0, level_), -1);
  const Poly2 py = Collapse(model_.forward[1].map, Scaled(model_, 1, level_), -1);
  const Eigen::Vector2d span = model_.board_max - model_.board_min;
  const Eigen::Vector2d lo = model_.board_min - options_.margin * span, hi = model_.board_max + options_.margin * span;
  plane_scale_ = options_.plane_scale;
  if (plane_scale_ <= 0) {
    // About the image's own resolution: the box's area in pixels over its area on the board.
    const double bx[4] = {model_.board_min.x(), model_.board_max.x(), model_.board_max.x(), model_.board_min.x()};
    const double by[4] = {model_.board_min.y(), model_.board_min.y(), model_.board_max.y(), model_.board_max.y()};
    double area = 0;
    for (int k = 0; k < 4; ++k) {
      const int n = (k + 1) % 4;
      const double xk = Evaluate(px, bx[k], by[k]), yk = Evaluate(py, bx[k], by[k]);
      const double xn = Evaluate(px, bx[n], by[n]), yn = Evaluate(py, bx[n], by[n]);
      area += xk * yn - xn * yk;
    }
    plane_scale_ = std::sqrt(std::abs(0.5 * area) / (span.x() * span.y()));
  }
  if (!std::isfinite(plane_scale_) || plane_scale_ <= 0) throw InputError("--scale must be a positive number of px per board unit");
  const int width = static_cast<int>(std::ceil((hi.x() - lo.x()) * plane_scale_)) + 1;
  const int height = static_cast<int>(std::ceil((hi.y() - lo.y()) * plane_scale_)) + 1;
  if (width > 20000 || height > 20000) {
    throw InputError("--scale " + std::to_string(plane_scale_) + " gives a " + std::to_string(width) + "x" +
                     std::to_string(height) + " orthophoto; choose fewer px per board unit");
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
  inside_.create(size_, CV_8UC1);
  // The domain: pixels whose board point, by the inverse, is inside the corners' box.
  const Poly2 bx = Collapse(model_.inverse[0].map, 0.0, 0), by = Collapse(model_.inverse[1].map, 0.0, 0);
  const double limit = options_.margin;
  const Eigen::Vector2d span = model_.board_max - model_.board_min;
  for (int v = 0; v < size_.height; ++v) {
    float* mx = map_x_.ptr<float>(v);
    float* my = map_y_.ptr<float>(v);
    uchar* in = inside_.ptr<uchar>(v);
    for (int i = 0; i < size_.width; ++i) {
      mx[i] = static_cast<float>(i);
      my[i] = static_cast<float>(v);
      // The geometric inverse at the intensity axis' centre (its degree there is usually 0).
      const double x = Evaluate(bx, i, v), y = Evaluate(by, i, v);
      in[i] = x >= model_.board_min.x() - limit * span.x() && x <= model_.board_max.x() + limit * span.x() &&
                      y >= model_.board_min.y() - limit * span.y() && y <= model_.board_max.y() + limit * span.y()
                  ? 255
                  : 0;
    }
  }
}

void Undistorter::BuildPhotometricMaps() {
  const PolynomialMap& level_map = model_.inverse[2].map;
  const AxisScaling& s = level_map.scaling();
  intensity_center_ = s.center()[2];
  intensity_half_range_ = s.half_range()[2];
  const int degree = level_map.exponents().max_degrees()[2];
  std::vector<Poly2> parts;
  for (int k = 0; k <= degree; ++k) parts.push_back(Collapse(level_map, 0.0, k));
  level_coefficients_.assign(degree + 1, cv::Mat());
  for (int k = 0; k <= degree; ++k) level_coefficients_[k].create(size_, CV_32FC1);
  // Per output pixel, at its source pixel: powers of t1 and t2 once, then every part.
  const Poly2& p0 = parts[0];
  std::vector<double> pow1(p0.n1 + 1), pow2(p0.n2 + 1);
  for (int v = 0; v < size_.height; ++v) {
    const float* mx = map_x_.ptr<float>(v);
    const float* my = map_y_.ptr<float>(v);
    for (int i = 0; i < size_.width; ++i) {
      const double t1 = (mx[i] - p0.c1) / p0.h1, t2 = (my[i] - p0.c2) / p0.h2;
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
        level_coefficients_[k].ptr<float>(v)[i] = static_cast<float>(sum);
      }
    }
  }
}

cv::Mat Undistorter::Apply(const cv::Mat& image, ApplyReport* report) const {
  if (image.cols != model_.width || image.rows != model_.height) {
    throw InputError("the image is " + std::to_string(image.cols) + "x" + std::to_string(image.rows) +
                     " but the calibration is for " + std::to_string(model_.width) + "x" + std::to_string(model_.height));
  }
  if (image.depth() != CV_8U && image.depth() != CV_16U) throw InputError("undistort reads 8- or 16-bit images");
  ApplyReport r;
  r.outside_domain = outside_;
  if (!options_.photometric) {
    cv::Mat out;
    cv::remap(image, out, fixed_xy_, fixed_frac_, cv::INTER_LINEAR, cv::BORDER_CONSTANT, cv::Scalar::all(options_.fill));
    if (outside_ > 0) out.setTo(cv::Scalar::all(options_.fill), ~inside_);
    if (report) *report = r;
    return out;
  }
  const int bits = image.depth() == CV_16U ? 16 : 8;
  if (bits != model_.bit_depth) {
    throw InputError("the image is " + std::to_string(bits) + "-bit but the calibration's intensities are " +
                     std::to_string(model_.bit_depth) + "-bit; photometric correction needs the same scale");
  }
  // Interpolate in 16 bits (8-bit input × 256) so that the remap keeps sub-DN precision.
  cv::Mat source = image, resampled;
  const double to_dn = bits == 8 ? 1.0 / 256.0 : 1.0;
  if (bits == 8) image.convertTo(source, CV_16U, 256.0);
  cv::remap(source, resampled, fixed_xy_, fixed_frac_, cv::INTER_LINEAR, cv::BORDER_CONSTANT, cv::Scalar::all(0));
  const int channels = image.channels();
  cv::Mat out(size_, CV_32FC(channels));
  // Noise puts a bright pixel a little above the brightest calibrated white: 5 % of the range
  // beyond either end is evaluated, further is outside.
  const double tolerance = 0.05 * (model_.intensity_max - model_.intensity_min);
  const float lo = static_cast<float>(model_.intensity_min - tolerance);
  const float hi = static_cast<float>(model_.intensity_max + tolerance);
  const float scale = static_cast<float>(to_dn / intensity_half_range_);
  const float offset = static_cast<float>(-intensity_center_ / intensity_half_range_);
  const float dn = static_cast<float>(to_dn), fill = static_cast<float>(options_.fill);
  const int degree = static_cast<int>(level_coefficients_.size()) - 1;
  int outside_intensity = 0;
  std::vector<const float*> c(degree + 1);
  for (int v = 0; v < size_.height; ++v) {
    const uint16_t* in = resampled.ptr<uint16_t>(v);
    const uchar* mask = inside_.ptr<uchar>(v);
    float* o = out.ptr<float>(v);
    for (int k = 0; k <= degree; ++k) c[k] = level_coefficients_[k].ptr<float>(v);
    for (int i = 0; i < size_.width; ++i) {
      for (int ch = 0; ch < channels; ++ch) {
        const float value = in[i * channels + ch];
        const float i_dn = value * dn;
        const float t = value * scale + offset;
        float level = c[degree][i];
        for (int k = degree - 1; k >= 0; --k) level = level * t + c[k][i];
        const bool in_range = i_dn >= lo && i_dn <= hi;
        outside_intensity += mask[i] && !in_range;
        o[i * channels + ch] = mask[i] && in_range ? level : fill;
      }
    }
  }
  if (iterate_level_) {
    // The geometry depends on the level: refine each pixel's source and level together.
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
            const Eigen::Vector3d b = model_.board_to_pixel.inverse() * Eigen::Vector3d(i, v, 1.0);
            board = b.head(2) / b.z();
          } else if (options_.geometry == Geometry::kPlane) {
            const Eigen::Vector2d span = model_.board_max - model_.board_min;
            board = {model_.board_min.x() - options_.margin * span.x() + i / plane_scale_,
                     model_.board_max.y() + options_.margin * span.y() - v / plane_scale_};
          } else {
            break;
          }
          const Eigen::Vector3d z = model_.Forward(Eigen::Vector3d(board.x(), board.y(), level));
          const int x0 = static_cast<int>(std::floor(z.x())), y0 = static_cast<int>(std::floor(z.y()));
          if (x0 < 0 || y0 < 0 || x0 + 1 >= source.cols || y0 + 1 >= source.rows) break;
          const double fx = z.x() - x0, fy = z.y() - y0;
          for (int ch = 0; ch < channels; ++ch) {
            auto at = [&](int yy, int xx) { return static_cast<double>(source.ptr<uint16_t>(yy)[xx * channels + ch]); };
            const double value = (1 - fy) * ((1 - fx) * at(y0, x0) + fx * at(y0, x0 + 1)) +
                                 fy * ((1 - fx) * at(y0 + 1, x0) + fx * at(y0 + 1, x0 + 1));
            y = Eigen::Vector3d(z.x(), z.y(), value * to_dn);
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

void CameraMapsDirect(const calib::CalibrationModel& model, double level, cv::Mat* map_x, cv::Mat* map_y) {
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
