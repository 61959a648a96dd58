#pragma once
// libapriltag behind a small interface (internal to orthocal::detect): a pool of detectors, one
// per concurrent caller, each with its own family object, run on 8-bit images.

#include <memory>
#include <string>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "orthocal/detect/board_detector.h"

namespace orthocal::detect::internal {

// The smallest image side, after decimation, that Detect hands to libapriltag: 16 px.
constexpr int kMinApriltagSide = 16;

class AprilTagRunner {
 public:
  // `family` as in a target spec; `border_bits` widens the family for 2-bit borders.
  AprilTagRunner(const std::string& family, int border_bits);
  ~AprilTagRunner();
  AprilTagRunner(const AprilTagRunner&) = delete;
  AprilTagRunner& operator=(const AprilTagRunner&) = delete;

  // The tags libapriltag finds in an 8-bit gray image, in its native corner convention ((0,0) at
  // the top-left pixel's corner), by id. None when the decimated image is smaller than
  // kMinApriltagSide. Safe to call from several threads at once.
  std::vector<RawTag> Detect(const cv::Mat& gray8, double quad_decimate, bool refine_edges) const;

 private:
  struct Pool;
  std::unique_ptr<Pool> pool_;
};

}  // namespace orthocal::detect::internal
