// remap maps for the export: the undistorters' own maps, checked against per-pixel evaluation.
#include <algorithm>
#include <cmath>

#include <opencv2/core.hpp>

#include "orthocal/correct/camera_undistort.h"
#include "orthocal/correct/undistort.h"
#include "orthocal/interop/camera_export.h"

namespace orthocal::interop {
namespace {

// The largest |a − b| over the pixels where both maps are finite (and, with a mask, inside it), px.
double MapDistanceMax(const cv::Mat& ax, const cv::Mat& ay, const cv::Mat& bx, const cv::Mat& by,
                      const cv::Mat& mask = cv::Mat()) {
  double worst = 0;
  for (int r = 0; r < ax.rows; ++r) {
    for (int c = 0; c < ax.cols; ++c) {
      if (!mask.empty() && mask.at<unsigned char>(r, c) == 0) continue;
      const double dx = ax.at<float>(r, c) - bx.at<float>(r, c),
                   dy = ay.at<float>(r, c) - by.at<float>(r, c);
      const double e = std::hypot(dx, dy);
      if (std::isfinite(e)) worst = std::max(worst, e);
    }
  }
  return worst;
}

// An undistorter's float maps, copied out of it.
template <class Undistorter>
RemapMaps MapsOf(const Undistorter& u) {
  RemapMaps maps;
  maps.map_x = u.map_x().clone();
  maps.map_y = u.map_y().clone();
  return maps;
}

}  // namespace

RemapMaps CameraRemapMaps(const model::CameraModel& model, double alpha, double level) {
  correct::CameraUndistortOptions o;
  o.alpha = alpha;
  o.level = level;
  o.float_maps = true;
  o.coverage = false;
  const correct::CameraUndistorter u(model, o);
  RemapMaps maps = MapsOf(u);
  maps.camera_matrix = u.camera_matrix();
  maps.has_camera_matrix = true;
  cv::Mat dx, dy;
  correct::CameraModelMapsDirect(model, u.camera_matrix(), u.level(), u.output_size(), &dx, &dy);
  maps.interpolation_max = MapDistanceMax(maps.map_x, maps.map_y, dx, dy);
  return maps;
}

RemapMaps PlaneRemapMaps(const model::PlaneModel& model, double level) {
  correct::UndistortOptions o;
  o.geometry = correct::Geometry::kCamera;
  o.level = level;
  o.float_maps = true;
  const correct::Undistorter u(model, o);
  RemapMaps maps = MapsOf(u);
  cv::Mat dx, dy;
  correct::CameraMapsDirect(model, u.level(), &dx, &dy);
  maps.interpolation_max = MapDistanceMax(maps.map_x, maps.map_y, dx, dy, u.inside());
  return maps;
}

}  // namespace orthocal::interop
