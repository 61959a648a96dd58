#include "tag_search.h"

#include <algorithm>
#include <cstdint>
#include <set>

#include <opencv2/imgproc.hpp>

namespace orthocal::detect::internal {

cv::Mat EightBitView(const cv::Mat& gray) {
  if (gray.depth() == CV_8U) return gray;
  std::vector<uint16_t> values;
  values.reserve(gray.total() / 16 + 1);
  for (int y = 0; y < gray.rows; y += 4) {
    const uint16_t* row = gray.ptr<uint16_t>(y);
    for (int x = 0; x < gray.cols; x += 4) values.push_back(row[x]);
  }
  std::sort(values.begin(), values.end());
  const double lo = values[values.size() / 200],
               hi = std::max<double>(values[values.size() * 199 / 200], lo + 1);
  cv::Mat out;
  gray.convertTo(out, CV_8U, 255.0 / (hi - lo), -lo * 255.0 / (hi - lo));
  return out;
}

double MemoryBoundDecimate(const cv::Mat& view8, double requested) {
  // libapriltag's connected components take 8 bytes a pixel of the decimated image; above
  // kFullResolutionPixels, decimating keeps the search within about 2 bytes a pixel.
  const double pixels = static_cast<double>(view8.total());
  if (pixels <= kFullResolutionPixels) return requested;
  return std::max(requested, std::min(4.0, std::ceil(std::sqrt(pixels / kFullResolutionPixels))));
}

TagSet SearchTags(const BoardFrame& frame, const AprilTagRunner& apriltag, const cv::Mat& view8,
                  double first_decimate, std::vector<TagRejection>* rejections) {
  first_decimate = MemoryBoundDecimate(view8, first_decimate);
  TagSet tags;
  std::set<int> seen_ids, rejected_ids;
  // Where a Kalibr grid's corner squares touch the tags at their corners, a board turned about
  // 45° in the image joins square and tag through side-adjacent pixels, and libapriltag finds
  // one blob and no quad (a real TUM-VI frame turned 45°: 1 tag of 36). The image with its dark
  // parts thinned by a pixel (a 3 × 3 maximum) separates them; its quads' corners lie about a
  // pixel inside the tag's, which the refinement's search covers.
  cv::Mat thinned;
  const std::vector<std::pair<double, bool>> passes = {
      {first_decimate, false}, {2.0, false}, {3.0, false}, {first_decimate, true}, {2.0, true}};
  for (const auto& [decimate, thin] : passes) {
    if (static_cast<int>(seen_ids.size()) >= frame.spec().tag_count()) break;
    if (decimate < first_decimate) continue;
    if (thin && thinned.empty()) cv::dilate(view8, thinned, cv::Mat::ones(3, 3, CV_8U));
    std::map<int, int> count;
    const std::vector<RawTag> raws = apriltag.Detect(thin ? thinned : view8, decimate, true);
    for (const RawTag& raw : raws) ++count[raw.id];
    for (const RawTag& raw : raws) {
      if (seen_ids.count(raw.id) || rejected_ids.count(raw.id)) continue;
      if (!frame.board().HasTag(raw.id)) {
        rejected_ids.insert(raw.id);
        rejections->push_back({raw.id, "id not on the target"});
        continue;
      }
      if (count[raw.id] > 1) {
        rejected_ids.insert(raw.id);
        rejections->push_back({raw.id, "detected twice"});
        continue;
      }
      FoundTag t;
      t.id = raw.id;
      for (int k = 0; k < 4; ++k) t.corners[k] = {raw.corners[k][0] - 0.5, raw.corners[k][1] - 0.5};
      tags[raw.id] = t;
      seen_ids.insert(raw.id);
    }
  }
  return tags;
}

}  // namespace orthocal::detect::internal
