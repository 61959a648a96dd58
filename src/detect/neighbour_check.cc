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

namespace {

// Where a tag with too few neighbours for the 3 × 3 map is checked: a map of its 5 × 5
// neighbourhood and its own other three corners, so that a tag at the board's corner, all of
// whose neighbours lie to one side, is not judged by an extrapolation alone.
std::optional<LocalMap> MapWithoutCorner(const BoardFrame& frame, const TagSet& tags, int id,
                                         int k) {
  std::vector<cv::Point2d> board, image;
  frame.NeighbourCorners(tags, id, false, &board, &image, 2);
  const FoundTag& t = tags.at(id);
  for (int j = 0; j < 4; ++j) {
    if (j == k) continue;
    board.push_back(frame.Corner(id, j));
    image.emplace_back(t.corners[j].x(), t.corners[j].y());
  }
  const cv::Point2d c = frame.Corner(id, k);
  return LocalMap::Fit(board, image, Eigen::Vector2d(c.x, c.y), 2 * frame.pitch(), frame.pitch());
}

}  // namespace

CornerFlags CheckCornersAgainstNeighbours(const BoardFrame& frame, const CornerRefiner& refiner,
                                          TagSet* tags, CornerFlags* refined, int* repaired) {
  CornerFlags dropped;
  for (auto& [id, t] : *tags) dropped[id] = {false, false, false, false};
  // Every map from the corners as they came to the check, so that a repair cannot move the
  // prediction of a corner checked after it.
  const TagSet before = *tags;
  for (auto& [id, t] : *tags) {
    const std::optional<LocalMap> near_map = frame.NeighbourhoodMap(before, id, false);
    for (int k = 0; k < 4; ++k) {
      if (!near_map && !(*refined)[id][k]) {
        dropped[id][k] = true;
        continue;
      }
      const std::optional<LocalMap> map =
          near_map ? near_map : MapWithoutCorner(frame, before, id, k);
      if (!map) continue;
      const cv::Point2d bc = frame.Corner(id, k);
      const double lev = near_map ? 1.0 : map->Leverage(Eigen::Vector2d(bc.x, bc.y));
      // A corner the refinement could not place is libapriltag's (good to a few tenths of a
      // pixel at best): a noisy map does not widen its limit.
      const double limit =
          std::max({0.35, 0.07 * BoardFrame::TagPixels(t) * frame.cell() / frame.tag_size(),
                    (*refined)[id][k] ? 4.0 * map->residual_rms() * lev : 0.0});
      // Without the 3 × 3 map the prediction is partly an extrapolation: a corner beyond the
      // limit is refined again from it, and kept where it was if that does not agree with the
      // prediction either, unless it is farther off than a tenth of the tag.
      const double keep_limit = near_map ? limit : std::max(limit, 0.1 * BoardFrame::TagPixels(t));
      const Eigen::Vector2d predicted = (*map)(Eigen::Vector2d(bc.x, bc.y));
      const double off = (predicted - t.corners[k]).norm();
      if (off <= limit) continue;
      FoundTag moved = t;
      moved.corners[k] = predicted;
      const auto hm = frame.TagHomography(moved);
      std::optional<Eigen::Vector2d> again;
      if (hm) again = refiner.Refine(moved, *hm, k, std::nullopt, nullptr, nullptr);
      if (again && (*again - predicted).norm() <= limit) {
        t.corners[k] = *again;
        (*refined)[id][k] = true;
        ++*repaired;
      } else if (off > keep_limit) {
        dropped[id][k] = true;
      }
    }
  }
  return dropped;
}

}  // namespace orthocal::detect::internal
