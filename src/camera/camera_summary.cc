#include "orthocal/camera/camera_summary.h"

#include <algorithm>
#include <string>
#include <vector>

namespace orthocal::camera {

CameraFigures FiguresOf(const CameraCalibration& c) {
  const model::CameraModel& m = c.model;
  CameraFigures out;
  for (const model::CameraView& v : m.views) (v.excluded ? out.views_excluded : out.views_used)++;
  out.axis = m.Forward(Eigen::Vector2d::Zero(), m.gauge_level, &out.at_axis);
  std::vector<int> order;
  for (size_t i = 0; i < m.views.size(); ++i) order.push_back(static_cast<int>(i));
  std::stable_sort(order.begin(), order.end(), [&](int x, int y) {
    return m.views[static_cast<size_t>(x)].rms > m.views[static_cast<size_t>(y)].rms;
  });
  order.resize(std::min<size_t>(order.size(), 5));
  out.worst_views = order;
  if (m.photometry) {
    const model::FramePhotometry& p = *m.photometry;
    out.photometry_source =
        p.white_samples == 0 ? std::to_string(p.flats) + " flats of every view"
        : p.flats == 0       ? "the white gaps of every view"
                       : std::to_string(p.flats) + " flats and the white gaps of views without";
  }
  return out;
}

}  // namespace orthocal::camera
