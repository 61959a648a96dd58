#include "apriltag_runner.h"

#include <algorithm>
#include <mutex>

#include <apriltag/apriltag.h>

#include "orthocal/core/error.h"
#include "orthocal/target/tag_family.h"

namespace orthocal::detect::internal {

struct AprilTagRunner::Pool {
  std::string family_name;
  int border_bits = 1;
  std::mutex mutex;
  std::vector<apriltag_detector_t*> all, idle;
  // One family object per detector: libapriltag keeps its decoding table in the family, so a
  // family shared by two detectors would have its table replaced (and leaked) by the second.
  std::vector<std::shared_ptr<apriltag_family>> families;

  ~Pool() {
    for (apriltag_detector_t* td : all) apriltag_detector_destroy(td);  // frees the tables
    families.clear();
  }
  apriltag_detector_t* Acquire(double decimate, bool refine_edges) {
    apriltag_detector_t* td = nullptr;
    {
      std::lock_guard<std::mutex> lock(mutex);
      if (!idle.empty()) {
        td = idle.back();
        idle.pop_back();
      }
    }
    if (td == nullptr) {
      std::shared_ptr<apriltag_family> family =
          target::CreateDetectionFamily(family_name, border_bits);
      td = apriltag_detector_create();
      apriltag_detector_add_family_bits(td, family.get(), 2);
      td->nthreads = 1;
      std::lock_guard<std::mutex> lock(mutex);
      all.push_back(td);
      families.push_back(std::move(family));
    }
    td->quad_decimate = static_cast<float>(decimate);
    td->refine_edges = refine_edges;
    return td;
  }
  void Release(apriltag_detector_t* td) {
    std::lock_guard<std::mutex> lock(mutex);
    idle.push_back(td);
  }
};

AprilTagRunner::AprilTagRunner(const std::string& family, int border_bits)
    : pool_(std::make_unique<Pool>()) {
  pool_->family_name = family;
  pool_->border_bits = border_bits;
  target::GetTagFamily(family);  // an unknown family fails here, not in a worker
}

AprilTagRunner::~AprilTagRunner() = default;

std::vector<RawTag> AprilTagRunner::Detect(const cv::Mat& gray8, double quad_decimate,
                                           bool refine_edges) const {
  if (gray8.type() != CV_8UC1) throw InputError("libapriltag needs an 8-bit gray image");
  // libapriltag's quad thresholding reads out of bounds on images a few pixels across (a 6 px tall
  // image crashes it). No tag fits in fewer than kMinApriltagSide pixels after decimation anyway.
  if (std::min(gray8.cols, gray8.rows) < kMinApriltagSide * std::max(1.0, quad_decimate)) return {};
  apriltag_detector_t* td = pool_->Acquire(quad_decimate, refine_edges);
  image_u8_t im = {gray8.cols, gray8.rows, static_cast<int32_t>(gray8.step),
                   const_cast<uint8_t*>(gray8.data)};
  zarray_t* found = apriltag_detector_detect(td, &im);
  std::vector<RawTag> out;
  for (int i = 0; i < zarray_size(found); ++i) {
    apriltag_detection_t* d;
    zarray_get(found, i, &d);
    RawTag t;
    t.id = d->id;
    t.hamming = d->hamming;
    for (int k = 0; k < 4; ++k) {
      t.corners[k][0] = d->p[k][0];
      t.corners[k][1] = d->p[k][1];
    }
    out.push_back(t);
  }
  apriltag_detections_destroy(found);
  pool_->Release(td);
  std::sort(out.begin(), out.end(), [](const RawTag& a, const RawTag& b) { return a.id < b.id; });
  return out;
}

}  // namespace orthocal::detect::internal
