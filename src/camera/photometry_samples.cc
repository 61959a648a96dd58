#include "photometry_samples.h"

#include <algorithm>
#include <cmath>
#include <string>

#include <opencv2/core.hpp>

#include "orthocal/core/error.h"
#include "orthocal/detect/board_detector.h"
#include "orthocal/io/image_io.h"

namespace orthocal::camera {
namespace {

// The hull shrunk towards its centroid by `fraction`: the board's white reaches past its corners,
// but the hull's own edge runs through tag corners.
std::vector<Eigen::Vector2d> Shrunk(const std::vector<Eigen::Vector2d>& hull, double fraction) {
  Eigen::Vector2d c = Eigen::Vector2d::Zero();
  for (const Eigen::Vector2d& p : hull) c += p / static_cast<double>(hull.size());
  std::vector<Eigen::Vector2d> out;
  for (const Eigen::Vector2d& p : hull) out.push_back(c + (1.0 - fraction) * (p - c));
  return out;
}

}  // namespace

PhotometrySources FindPhotometrySources(const detect::CaptureManifest& manifest,
                                        const model::CameraModel& m,
                                        const detect::ManifestDetection* detections) {
  PhotometrySources out;
  for (size_t v = 0; v < m.views.size(); ++v) {
    const model::CameraView& view = m.views[v];
    if (view.excluded || view.hull.size() < 3) continue;
    const size_t before = out.flats.size();
    for (const detect::ManifestImage& f : manifest.flats) {
      if (f.pose == view.id && f.level > 0) {
        out.flats.push_back({static_cast<int>(v), &f});
        out.levels.insert(f.level);
      }
    }
    if (out.flats.size() > before || !detections) continue;
    for (const detect::CaptureDetection& c : detections->captures) {
      if (c.pose != view.id || !(c.level > 0) || c.white_samples.empty()) continue;
      for (const detect::WhiteSample& w : c.white_samples)
        out.white.push_back({static_cast<int>(v), w.pixel_x, w.pixel_y, w.intensity, c.level});
      out.levels.insert(c.level);
    }
  }
  return out;
}

double PhotometrySampleStep(const std::vector<PhotometryFlat>& flats, const model::CameraModel& m,
                            double finest, int max_samples) {
  double area = 0;
  for (const PhotometryFlat& f : flats) {
    const auto& h = m.views[static_cast<size_t>(f.view)].hull;
    for (size_t i = 0; i < h.size(); ++i) {
      const Eigen::Vector2d& a = h[i];
      const Eigen::Vector2d& b = h[(i + 1) % h.size()];
      area += 0.5 * (a.x() * b.y() - b.x() * a.y());
    }
  }
  double step = finest;
  while (std::abs(area) / (step * step) > max_samples) step *= 1.25;
  return step;
}

std::vector<PhotometrySample> SampleFlats(const std::vector<PhotometryFlat>& flats,
                                          const model::CameraModel& m, double step) {
  std::vector<std::vector<PhotometrySample>> per_flat(flats.size());
  std::vector<std::string> errors(flats.size());
  cv::parallel_for_(cv::Range(0, static_cast<int>(flats.size())), [&](const cv::Range& range) {
    for (int i = range.start; i < range.end; ++i) {
      const PhotometryFlat& f = flats[static_cast<size_t>(i)];
      try {
        const cv::Mat image = io::ReadGrayImage(f.image->path);
        if (image.cols != m.width || image.rows != m.height) {
          errors[static_cast<size_t>(i)] = f.image->path + ": the flat is " +
                                           std::to_string(image.cols) + "x" +
                                           std::to_string(image.rows) + " but the camera is " +
                                           std::to_string(m.width) + "x" + std::to_string(m.height);
          continue;
        }
        const std::vector<Eigen::Vector2d> hull =
            Shrunk(m.views[static_cast<size_t>(f.view)].hull, 0.03);
        double x0 = 1e300, y0 = 1e300, x1 = -1e300, y1 = -1e300;
        for (const Eigen::Vector2d& p : hull)
          x0 = std::min(x0, p.x()), y0 = std::min(y0, p.y()), x1 = std::max(x1, p.x()),
          y1 = std::max(y1, p.y());
        int excluded = 0;
        for (double y = std::ceil(y0 / step) * step; y <= y1; y += step) {
          for (double x = std::ceil(x0 / step) * step; x <= x1; x += step) {
            if (!model::InsideConvexPolygon(hull, Eigen::Vector2d(x, y))) continue;
            const auto v = detect::SampleFlat(image, x, y, &excluded);
            if (v) per_flat[static_cast<size_t>(i)].push_back({f.view, x, y, *v, f.image->level});
          }
        }
      } catch (const InputError& e) {
        // the image cannot be read: reported below, after the other threads
        errors[static_cast<size_t>(i)] = e.what();
      }
    }
  });
  for (const std::string& e : errors) {
    if (!e.empty()) throw InputError(e);
  }
  std::vector<PhotometrySample> samples;
  for (const auto& s : per_flat) samples.insert(samples.end(), s.begin(), s.end());
  return samples;
}

}  // namespace orthocal::camera
