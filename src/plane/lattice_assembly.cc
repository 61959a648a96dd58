#include "orthocal/plane/lattice_assembly.h"

#include <algorithm>
#include <array>
#include <map>
#include <set>

#include "orthocal/core/error.h"
#include "orthocal/core/lattice.h"
#include "orthocal/detect/corner_observations.h"

namespace orthocal::plane {

LatticeObservations AssembleLattice(const detect::ManifestDetection& detections,
                                    bool with_intensity) {
  LatticeObservations out;
  out.with_intensity = with_intensity;
  std::vector<std::array<double, 6>> rows;
  std::map<double, LevelCompleteness> levels;
  for (const detect::CaptureDetection& c : detections.captures) {
    LevelCompleteness& level = levels[c.level];
    level.level = c.level;
    ++level.captures;
    std::set<int> missing(level.missing_tags.begin(), level.missing_tags.end());
    missing.insert(c.missing_tags.begin(), c.missing_tags.end());
    level.missing_tags.assign(missing.begin(), missing.end());
  }
  for (const detect::CornerObservation& k : detect::CornerObservations(detections)) {
    if (with_intensity && !k.intensity) {
      ++out.dropped_without_intensity;
      continue;
    }
    rows.push_back(
        {k.board_x, k.board_y, k.level, k.pixel_x, k.pixel_y, k.intensity ? *k.intensity : 0.0});
    out.capture.push_back(k.capture);
  }
  if (rows.empty()) {
    throw InputError(detections.manifest + ": no lattice points" +
                     (with_intensity
                          ? " with a sampled intensity (are there flats at the capture levels?)"
                          : " (no tags were detected)"));
  }
  const int zc = with_intensity ? 3 : 2;
  out.x.resize(static_cast<Eigen::Index>(rows.size()), 3);
  out.z.resize(static_cast<Eigen::Index>(rows.size()), zc);
  for (size_t r = 0; r < rows.size(); ++r) {
    for (int j = 0; j < 3; ++j) out.x(static_cast<Eigen::Index>(r), j) = rows[r][j];
    for (int j = 0; j < zc; ++j) out.z(static_cast<Eigen::Index>(r), j) = rows[r][3 + j];
  }
  for (const auto& [level, l] : levels) out.levels.push_back(l);
  out.complete = AnalyzeLattice(out.x).complete;
  return out;
}

}  // namespace orthocal::plane
