#include "tag_search.h"

#include <algorithm>
#include <cstdint>
#include <set>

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
  const double lo = values[values.size() / 200], hi = std::max<double>(values[values.size() * 199 / 200], lo + 1);
  cv::Mat out;
  gray.convertTo(out, CV_8U, 255.0 / (hi - lo), -lo * 255.0 / (hi - lo));
  return out;
}

TagSet SearchTags(const BoardFrame& frame, const AprilTagRunner& apriltag, const cv::Mat& view8,
                  double first_decimate, std::vector<TagRejection>* rejections) {
  TagSet tags;
  std::set<int> seen_ids, rejected_ids;
  for (double decimate : {first_decimate, 2.0, 3.0}) {
    if (static_cast<int>(seen_ids.size()) >= frame.spec().tag_count()) break;
    if (decimate < first_decimate) continue;
    std::map<int, int> count;
    const std::vector<RawTag> raws = apriltag.Detect(view8, decimate, true);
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
