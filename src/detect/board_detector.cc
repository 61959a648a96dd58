#include "orthocal/detect/board_detector.h"

#include <set>

#include "apriltag_runner.h"
#include "board_frame.h"
#include "corner_refinement.h"
#include "neighbour_check.h"
#include "orthocal/core/error.h"
#include "orthocal/core/robust_statistics.h"
#include "tag_recovery.h"
#include "tag_search.h"

namespace orthocal::detect {

struct BoardDetector::Impl {
  Impl(const std::string& family, int border_bits) : apriltag(family, border_bits) {}
  internal::AprilTagRunner apriltag;
};

BoardDetector::BoardDetector(const target::BoardGeometry& board, DetectorOptions options)
    : board_(board),
      options_(options),
      impl_(std::make_unique<Impl>(board.spec().family, board.spec().border_bits)) {}

BoardDetector::~BoardDetector() = default;

std::vector<RawTag> BoardDetector::DetectRaw(const cv::Mat& gray8, double quad_decimate,
                                             bool refine_edges) const {
  return impl_->apriltag.Detect(gray8, quad_decimate, refine_edges);
}

ImageDetection BoardDetector::Detect(const cv::Mat& image) const {
  if (image.channels() != 1 || (image.depth() != CV_8U && image.depth() != CV_16U)) {
    throw InputError("detection needs an 8- or 16-bit gray image");
  }
  const internal::BoardFrame frame(board_);
  const cv::Mat& gray = image;  // the original intensities, for sampling and refinement
  const double full_scale = image.depth() == CV_16U ? 65535.0 : 255.0;
  const cv::Mat view = internal::EightBitView(image);
  ImageDetection result;

  internal::TagSet tags = internal::SearchTags(frame, impl_->apriltag, view, options_.quad_decimate,
                                               &result.rejections);
  internal::RejectInconsistentTags(frame, &tags, &result.rejections);
  const internal::CornerRefiner refiner(frame, gray, full_scale);
  if (options_.second_pass) {
    result.tags_recovered = internal::RecoverMissingTags(
        frame, impl_->apriltag, gray, view, full_scale, {options_.max_code_mismatches},
        options_.refine ? &refiner : nullptr, &tags);
  }
  internal::CornerFlags refined, dropped;
  for (const auto& [id, t] : tags) refined[id] = dropped[id] = {false, false, false, false};
  if (options_.refine) {
    refined = internal::RefineAllCorners(frame, refiner, &tags);
    dropped = internal::CheckCornersAgainstNeighbours(frame, refiner, &tags, &refined,
                                                      &result.corners_repaired);
  }

  // A corner beyond the frame's edge (a tag decoded while partly cut by it) was extrapolated,
  // never measured: it is dropped.
  auto in_frame = [&](const Eigen::Vector2d& x) {
    return x.x() >= 0 && x.y() >= 0 && x.x() <= image.cols - 1 && x.y() <= image.rows - 1;
  };
  for (const auto& [id, t] : tags) {
    result.tag_ids.push_back(id);
    for (int k = 0; k < 4; ++k) {
      if (dropped[id][k] || !in_frame(t.corners[k])) {
        ++result.corners_dropped;
        continue;
      }
      DetectedCorner dc;
      const target::BoardCorner bc = board_.Corner(id, k);
      dc.tag_id = id;
      dc.corner = k;
      dc.board_x = bc.x;
      dc.board_y = bc.y;
      dc.pixel_x = t.corners[k].x();
      dc.pixel_y = t.corners[k].y();
      dc.refined = refined[id][k];
      result.corners_refined += dc.refined;
      result.corners.push_back(dc);
    }
  }
  result.tags_detected = static_cast<int>(result.tag_ids.size());
  result.tags_rejected = static_cast<int>(result.rejections.size());
  result.pose_warning = PoseWarning(board_, result.tag_ids);
  return result;
}

std::string PoseWarning(const target::BoardGeometry& board, const std::vector<int>& tag_ids) {
  if (tag_ids.size() < 2) {
    return tag_ids.empty() ? "no tags found"
                           : "only 1 tag found: too few for a pose (2 or more are needed)";
  }
  const target::TargetSpec& spec = board.spec();
  std::set<int> rows, cols;
  for (int id : tag_ids) {
    rows.insert((id - spec.first_id) / spec.cols);
    cols.insert((id - spec.first_id) % spec.cols);
  }
  if (rows.size() == 1)
    return "every tag found is in one row of the board (collinear): too weak for a pose";
  if (cols.size() == 1)
    return "every tag found is in one column of the board (collinear): too weak for a pose";
  return "";
}

namespace {

// The unclipped pixels of the (2 half + 1)² window at a pixel: those at 0 or full scale are
// counted in *clipped; nullopt when more than half of the window's pixels in the image are.
std::optional<std::vector<double>> WindowValues(const cv::Mat& image, double pixel_x,
                                                double pixel_y, int half, int* clipped) {
  const int cx = static_cast<int>(std::lround(pixel_x)),
            cy = static_cast<int>(std::lround(pixel_y));
  const double full = image.depth() == CV_16U ? 65535.0 : 255.0;
  std::vector<double> values;
  int total = 0, out = 0;
  for (int y = std::max(0, cy - half); y <= std::min(image.rows - 1, cy + half); ++y) {
    for (int x = std::max(0, cx - half); x <= std::min(image.cols - 1, cx + half); ++x) {
      ++total;
      const double v = image.depth() == CV_16U ? image.at<uint16_t>(y, x) : image.at<uchar>(y, x);
      if (v <= 0 || v >= full) {
        ++out;
        continue;
      }
      values.push_back(v);
    }
  }
  if (clipped) *clipped += out;
  if (total == 0 || 2 * static_cast<int>(values.size()) <= total) return std::nullopt;
  return values;
}

}  // namespace

std::optional<double> SampleFlat(const cv::Mat& flat, double pixel_x, double pixel_y,
                                 int* excluded) {
  auto values = WindowValues(flat, pixel_x, pixel_y, kFlatWindowHalf, excluded);
  if (!values) return std::nullopt;
  // The mean of the middle 80 %: a hot or dead pixel cannot move it, and unlike a median it is
  // not held to whole DN where the noise is below one.
  std::vector<double>& v = *values;
  const auto trim = static_cast<std::ptrdiff_t>(v.size() / 10);
  std::nth_element(v.begin(), v.begin() + trim, v.end());
  std::nth_element(v.begin() + trim, v.end() - 1 - trim, v.end());
  double sum = 0;
  for (auto it = v.begin() + trim; it != v.end() - trim; ++it) sum += *it;
  return sum / static_cast<double>(v.size() - 2 * static_cast<size_t>(trim));
}

std::optional<double> SampleWindowMedian(const cv::Mat& image, double pixel_x, double pixel_y,
                                         int* excluded) {
  auto values = WindowValues(image, pixel_x, pixel_y, 2, excluded);
  if (!values) return std::nullopt;
  return Median(*values);
}

}  // namespace orthocal::detect
