#pragma once
// One component of the plane calibration (pixel_x, pixel_y, intensity forward; board_x, board_y,
// level inverse): its observations, the degree search by leave-one-tag-out, and the fit with
// outlier rounds. Private to the calib module; calibration.cc assembles the components.

#include <array>
#include <optional>
#include <string>
#include <vector>

#include "orthocal/detect/manifest_detection.h"
#include "orthocal/plane/calibration.h"

namespace orthocal::plane {

// Observations of one component: inputs, measured values, the leave-out group of each row (a
// board corner), and where each row came from, for outlier reports.
struct Observations {
  std::vector<std::array<double, 3>> x;
  std::vector<double> z;
  std::vector<int> group;
  std::vector<int> capture, tag, corner;

  void Add(const std::array<double, 3>& xi, double zi, int g, int cap, int t, int k) {
    x.push_back(xi);
    z.push_back(zi);
    group.push_back(g);
    capture.push_back(cap);
    tag.push_back(t);
    corner.push_back(k);
  }
  int size() const { return static_cast<int>(z.size()); }
};

// What one component is fitted over, and the range of its degree search.
struct ComponentSpec {
  std::string name, unit;
  std::vector<std::string> input_names;
  int dims = 3;
  std::vector<int> min_degree, max_degree;  // per axis, for auto
  bool try_board_total = false;             // auto also tries total-degree sets over the board axes
};

// Fits one component: the degree search (or the explicit degrees), then outlier rounds, and the
// search again without the outliers when it found any. Appends the outliers to *outliers. Throws
// InputError for explicit degrees of the wrong count or that the lattice cannot support, and for
// points too few to fit even the lowest degrees.
FittedComponent FitComponent(const ComponentSpec& spec, const Observations& o,
                             const CalibrationOptions& options,
                             const std::optional<std::vector<int>>& explicit_degrees,
                             const detect::ManifestDetection& detections,
                             std::vector<Outlier>* outliers);

}  // namespace orthocal::plane
