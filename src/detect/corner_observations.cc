#include "orthocal/detect/corner_observations.h"

#include <algorithm>
#include <map>

namespace orthocal::detect {

std::vector<std::string> ViewIds(const detect::ManifestDetection& detections) {
  std::vector<std::string> ids;
  for (const detect::CaptureDetection& c : detections.captures) {
    if (std::find(ids.begin(), ids.end(), c.pose) == ids.end()) ids.push_back(c.pose);
  }
  return ids;
}

std::vector<CornerObservation> CornerObservations(const detect::ManifestDetection& d) {
  std::map<std::string, int> view_of_pose;
  for (const std::string& id : ViewIds(d))
    view_of_pose.emplace(id, static_cast<int>(view_of_pose.size()));
  std::vector<CornerObservation> out;
  for (size_t i = 0; i < d.captures.size(); ++i) {
    const detect::CaptureDetection& c = d.captures[i];
    const int view = view_of_pose.at(c.pose);
    for (const detect::DetectedCorner& k : c.detection.corners) {
      CornerObservation o;
      o.capture = static_cast<int>(i);
      o.view = view;
      o.tag = k.tag_id;
      o.corner = k.corner;
      o.board_x = k.board_x;
      o.board_y = k.board_y;
      o.board_z = k.board_z;
      o.level = c.level;
      o.pixel_x = k.pixel_x;
      o.pixel_y = k.pixel_y;
      o.intensity = k.intensity;
      o.dark = k.dark_intensity;
      out.push_back(o);
    }
  }
  return out;
}

}  // namespace orthocal::detect
