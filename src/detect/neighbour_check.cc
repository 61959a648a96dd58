#include "neighbour_check.h"

#include <algorithm>

namespace orthocal::detect::internal {

std::vector<int> RejectInconsistentTags(const BoardFrame& frame, TagSet* tags,
                                        std::vector<TagRejection>* rejections) {
  std::vector<int> reject;
  for (const auto& [id, t] : *tags) {
    const auto h = frame.TagHomography(t);
    int seen = 0, agree = 0;
    for (int n : frame.Neighbours(id)) {
      const auto it = tags->find(n);
      if (it == tags->end()) continue;
      ++seen;
      double worst = 0;
      if (h) {
        for (int k = 0; k < 4; ++k) {
          const cv::Point2d b = frame.Corner(n, k);
          worst = std::max(worst, (Apply(*h, b.x, b.y) - it->second.corners[k]).norm());
        }
      }
      agree += h && worst < 0.6 * BoardFrame::TagPixels(t);
    }
    if (!h || (seen >= 2 && agree == 0)) reject.push_back(id);
  }
  for (int id : reject) {
    tags->erase(id);
    rejections->push_back({id, "geometry disagrees with its neighbours"});
  }
  return reject;
}

CornerFlags CheckCornersAgainstNeighbours(const BoardFrame& frame, const CornerRefiner& refiner,
                                          TagSet* tags, CornerFlags* refined, int* repaired) {
  CornerFlags dropped;
  for (auto& [id, t] : *tags) dropped[id] = {false, false, false, false};
  for (auto& [id, t] : *tags) {
    const std::optional<LocalMap> map = frame.NeighbourhoodMap(*tags, id, false);
    if (!map) continue;
    const double limit =
        std::max({0.35, 0.07 * BoardFrame::TagPixels(t) * frame.cell() / frame.tag_size(),
                  4.0 * map->residual_rms()});
    for (int k = 0; k < 4; ++k) {
      const cv::Point2d bc = frame.Corner(id, k);
      const Eigen::Vector2d predicted = (*map)(Eigen::Vector2d(bc.x, bc.y));
      if ((predicted - t.corners[k]).norm() <= limit) continue;
      FoundTag moved = t;
      moved.corners[k] = predicted;
      const auto hm = frame.TagHomography(moved);
      std::optional<Eigen::Vector2d> again;
      if (hm) again = refiner.Refine(moved, *hm, k, std::nullopt, nullptr, nullptr);
      if (again && (*again - predicted).norm() <= limit) {
        t.corners[k] = *again;
        (*refined)[id][k] = true;
        ++*repaired;
      } else {
        dropped[id][k] = true;
      }
    }
  }
  return dropped;
}

}  // namespace orthocal::detect::internal
