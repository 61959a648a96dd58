#pragma once
// Undistorting images with a camera model (calib.json version 2, many views): a pinhole image
// over the whole frame.
//
//  output pixel w ──K⁻¹──▶ ray (x, y, 1) ──core──▶ u ──P(u, level)──▶ source pixel
//
//  * K is the new camera matrix, chosen as OpenCV's getOptimalNewCameraMatrix chooses it: the
//    source frame's border is unprojected (64 points a side) and taken to the pinhole plane;
//    alpha 0 gives the largest rectangle inside it (every output pixel sees the frame), alpha 1
//    the smallest around it (every source pixel is kept), and K is interpolated between the two.
//    Rays beyond 80° from the axis are left out (a pinhole image cannot hold them).
//  * The maps are P at exact nodes 12 px apart and the bicubic between (correct/undistort.h).
//  * Coverage: an output pixel whose source pixel lies outside every used view's corner hull is
//    where P extrapolates. It is counted and flagged in `covered()` (0), and set to the fill
//    only with `fill_uncovered`.
//  * Photometric: when the model has the frame's photometry, the measured intensity at the source
//    pixel becomes the level (true relative radiance) through its level inverse.
//
//   correct::CameraUndistorter u(model, {.alpha = 0});
//   cv::Mat pinhole = u.Apply(image);

#include <optional>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "orthocal/correct/undistort.h"
#include "orthocal/model/camera_model.h"

namespace orthocal::correct {

struct CameraUndistortOptions {
  double alpha = 0;              // 0..1, as getOptimalNewCameraMatrix's
  std::optional<double> level;   // the level of the geometry (default: the top level)
  std::optional<cv::Size> size;  // the output's size (default: the model's)
  double fill = 0;               // value of output pixels outside the source frame
  bool fill_uncovered = false;   // also set pixels beyond the covered rays to `fill`
  bool photometric = false;      // intensity → level (needs the model's photometry)
  bool float_maps = false;       // keep the float maps too
  bool coverage = true;          // compute covered() and the counts (off: the maps alone)
  // A given new camera matrix instead of the alpha's, and the output's frame turned from the
  // camera's (p_output = rotation · p_camera): a rectified image (correct/stereo_rectify.h).
  std::optional<Eigen::Matrix3d> camera_matrix;
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
};

// The new camera matrix for `size` (see above). Throws InputError when too little of the border
// unprojects to rays within 80° of the axis to bound a rectangle.
Eigen::Matrix3d OptimalNewCameraMatrix(const model::CameraModel& model, double alpha, cv::Size size,
                                       double level);

class CameraUndistorter {
 public:
  // Throws InputError for alpha outside [0, 1], a level outside the calibrated range, or
  // photometric without the model's photometry.
  CameraUndistorter(const model::CameraModel& model, const CameraUndistortOptions& options);

  const Eigen::Matrix3d& camera_matrix() const { return k_; }
  cv::Size output_size() const { return size_; }
  double level() const { return level_; }
  const cv::Mat& map_x() const { return map_x_; }  // CV_32FC1, with float_maps
  const cv::Mat& map_y() const { return map_y_; }
  const cv::Mat& fixed_xy() const { return fixed_xy_; }
  const cv::Mat& fixed_frac() const { return fixed_frac_; }
  // 255 where the source pixel is inside the frame and inside some used view's hull (empty
  // without the coverage option; the counts are then 0).
  const cv::Mat& covered() const { return covered_; }
  int outside_frame() const {
    return outside_frame_;
  }                                             // output pixels whose source is off the frame
  int uncovered() const { return uncovered_; }  // inside the frame, beyond the covered rays

  // Geometry only: the input's type. Photometric: CV_32F per channel, in level units. Throws
  // InputError for an image of the wrong size (or, photometric, bit depth).
  cv::Mat Apply(const cv::Mat& image, ApplyReport* report = nullptr) const;

 private:
  model::CameraModel model_;
  CameraUndistortOptions options_;
  Eigen::Matrix3d k_ = Eigen::Matrix3d::Identity();
  double level_ = 1.0;
  cv::Size size_;
  cv::Mat map_x_, map_y_, in_frame_, covered_, fixed_xy_, fixed_frac_;
  int outside_frame_ = 0, uncovered_ = 0;
  LevelMaps level_maps_;      // photometric
  cv::Mat photometric_mask_;  // the pixels the photometric pass evaluates
};

// The source pixel of every output pixel by per-pixel evaluation (no interpolation), for tests
// and benchmarks of the node form. CV_32FC1 maps of `size`.
void CameraModelMapsDirect(const model::CameraModel& model, const Eigen::Matrix3d& k, double level,
                           cv::Size size, cv::Mat* map_x, cv::Mat* map_y);

}  // namespace orthocal::correct
