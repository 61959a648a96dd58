#pragma once
// Correcting images with a calibration: geometry (camera frame, board plane or none) and
// photometry (measured intensity → true relative radiance, in level units).
//
//  * camera: output pixel u → board x = H⁻¹u → source pixel y = P(x, level). Straight lines of the
//    board plane come out straight, in the camera's own frame. P(H⁻¹u) is evaluated exactly (Horner
//    in each board axis) on a grid of nodes 12 px apart and by the separable bicubic through them
//    elsewhere, down the columns then along each row: the maps are smooth polynomials, so this
//    differs from per-pixel evaluation by under 1e-3 px (tested), while costing a few operations
//    per pixel. The fixed-point maps remap uses are written in the same pass.
//  * plane: an orthophoto of the board plane, `plane_scale` px per board unit, board y up. Along
//    a row board y is fixed, so P collapses to a polynomial in board x (Horner again).
//  * none: the geometry is left as it is.
//  * photometric: level = L(y, I), the inverse's level component at the source pixel y and the
//    measured intensity I. Per output pixel the coefficients of L in I are precomputed, so a frame
//    costs a remap and a short Horner in I. When the geometry depends on the level, the source
//    pixel and the level are solved together by a short fixed-point iteration.
//
// Output pixels whose board point lies outside the calibrated domain (the corners' box, widened
// by `margin`), and photometric pixels whose intensity lies outside the calibrated range (widened
// by 5 % of it at either end, for noise), are set to `fill` and counted: a polynomial is never
// extrapolated without saying so.
//
//   correct::Undistorter u(model, {.geometry = correct::Geometry::kCamera});
//   cv::Mat out = u.Apply(image, &report);

#include <optional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "orthocal/model/plane_model.h"

namespace orthocal::correct {

enum class Geometry { kCamera, kPlane, kNone };

struct UndistortOptions {
  Geometry geometry = Geometry::kCamera;
  bool photometric = false;
  std::optional<double> level;  // the level the geometry is evaluated at (default: the top level)
  double plane_scale = 0;   // px per board unit for kPlane (0: about the image's own resolution)
  double margin = 0;        // fraction of the corners' box beyond it still treated as calibrated
  double fill = 0;          // value of pixels outside the calibrated domain
  bool float_maps = false;  // keep the float maps (map_x, map_y) of the camera geometry too
};

// Photometric correction's per-pixel form: level = Σ_k coefficients[k] · t^k at each output
// pixel, t = (intensity − intensity_center) / intensity_half_range (the level polynomial
// collapsed at the pixel's source position).
struct LevelMaps {
  std::vector<cv::Mat> coefficients;  // CV_32FC1, one per power of t
  double intensity_center = 0, intensity_half_range = 1;
};

struct ApplyReport {
  int outside_domain = 0;     // output pixels whose board point is outside the calibrated domain
  int outside_intensity = 0;  // photometric pixels whose intensity is outside the calibrated range
};

class Undistorter {
 public:
  // Builds the maps. Throws InputError for a photometric correction without a level inverse, or
  // a level outside the calibrated range.
  Undistorter(const model::PlaneModel& model, const UndistortOptions& options);

  cv::Size output_size() const { return size_; }
  // Source pixel of every output pixel (CV_32FC1; for the camera geometry only with
  // float_maps), and the calibrated-domain mask (CV_8UC1, 255 inside).
  const cv::Mat& map_x() const { return map_x_; }
  const cv::Mat& map_y() const { return map_y_; }
  const cv::Mat& inside() const { return inside_; }
  // remap's fixed-point maps (CV_16SC2 and CV_16UC1, as cv::convertMaps writes them).
  const cv::Mat& fixed_xy() const { return fixed_xy_; }
  const cv::Mat& fixed_frac() const { return fixed_frac_; }
  int outside_domain() const { return outside_; }
  double plane_scale() const { return plane_scale_; }
  double level() const { return level_; }

  // Corrects one image (8- or 16-bit, gray or colour). Geometry only: the input's type.
  // Photometric: CV_32F per channel, in level units (true relative radiance of the target's white
  // at each level). Throws InputError for an image of the wrong size or bit depth.
  cv::Mat Apply(const cv::Mat& image, ApplyReport* report = nullptr) const;

 private:
  void BuildCameraMaps();
  void BuildPlaneMaps();
  void BuildIdentityMaps();
  void BuildPhotometricMaps();

  model::PlaneModel model_;
  UndistortOptions options_;
  double level_ = 1.0;
  double plane_scale_ = 0;
  cv::Size size_;
  cv::Mat map_x_, map_y_, inside_;
  cv::Mat fixed_xy_, fixed_frac_;  // remap's fixed-point form of the maps
  int outside_ = 0;
  bool iterate_level_ = false;  // the geometry depends on the level: solve per pixel
  LevelMaps level_maps_;        // photometric
};

// Builds the camera-frame maps for `size` the straightforward way (per-pixel evaluation of the
// polynomial at H⁻¹u), for tests and benchmarks of the row-wise form.
void CameraMapsDirect(const model::PlaneModel& model, double level, cv::Mat* map_x, cv::Mat* map_y);

}  // namespace orthocal::correct
