#include "tag_recovery.h"

#include <algorithm>
#include <cmath>

#include <opencv2/imgproc.hpp>

#include "orthocal/target/tag_family.h"

namespace orthocal::detect::internal {
namespace {

// libapriltag on the region where tag `id` should be, upsampled 2×; its corners in the image
// (OpenCV convention), or nullopt.
std::optional<std::array<Eigen::Vector2d, 4>> DetectInPatch(const BoardFrame& frame,
                                                            const AprilTagRunner& apriltag,
                                                            const cv::Mat& view8,
                                                            const cv::Matx33d& h, int id) {
  const target::TargetSpec& spec = frame.spec();
  double x0 = 1e300, y0 = 1e300, x1 = -1e300, y1 = -1e300;
  for (int k = 0; k < 4; ++k) {
    const cv::Point2d bc = frame.Corner(id, k);
    const Eigen::Vector2d q = Apply(h, bc.x, bc.y);
    x0 = std::min(x0, q.x()), y0 = std::min(y0, q.y()), x1 = std::max(x1, q.x()),
    y1 = std::max(y1, q.y());
  }
  if (!(x1 - x0 < 1e5 && y1 - y0 < 1e5)) return std::nullopt;
  const double margin = 0.6 * std::max(x1 - x0, y1 - y0);
  const cv::Rect box =
      cv::Rect(cv::Point(static_cast<int>(x0 - margin), static_cast<int>(y0 - margin)),
               cv::Point(static_cast<int>(x1 + margin) + 1, static_cast<int>(y1 + margin) + 1)) &
      cv::Rect(0, 0, view8.cols, view8.rows);
  if (box.width < 8 || box.height < 8 || box.area() > 400 * 400) return std::nullopt;
  cv::Mat patch = view8(box).clone();
  if (spec.corner_squares) {
    // Corner squares touch the tag's corners and merge with its border into one blob, which
    // is why libapriltag missed it: paint them over with the patch's white.
    std::vector<uchar> values(patch.begin<uchar>(), patch.end<uchar>());
    std::nth_element(values.begin(), values.begin() + values.size() * 9 / 10, values.end());
    const uchar white = values[values.size() * 9 / 10];
    const auto [row, col] = frame.RowCol(id);
    const double g = spec.gap(), p = frame.pitch();
    for (int cy = row; cy <= row + 1; ++cy) {
      for (int cx = col; cx <= col + 1; ++cx) {
        const double sx0 = cx * p - g, sy0 = cy * p - g;
        std::vector<cv::Point> polygon;
        for (const auto& [ux, uy] : {std::pair<double, double>{0, 0}, {1, 0}, {1, 1}, {0, 1}}) {
          // 1.5 × the square about its centre: the prediction is rough, and a sliver of square
          // left touching the tag would merge them again.
          const double bx = sx0 + g * (0.5 + 1.5 * (ux - 0.5)),
                       by = sy0 + g * (0.5 + 1.5 * (uy - 0.5));
          const Eigen::Vector2d q = Apply(h, bx, by);
          polygon.emplace_back(static_cast<int>(std::lround(q.x() - box.x)),
                               static_cast<int>(std::lround(q.y() - box.y)));
        }
        cv::fillConvexPoly(patch, polygon, cv::Scalar(white), cv::LINE_8);
      }
    }
  }
  cv::resize(patch, patch, cv::Size(), 2.0, 2.0, cv::INTER_CUBIC);
  for (const RawTag& raw : apriltag.Detect(patch, 1.0, true)) {
    if (raw.id != id) continue;
    std::array<Eigen::Vector2d, 4> corners;
    for (int k = 0; k < 4; ++k) {
      // Native → OpenCV in the patch, then undo the 2× resize (pixel areas aligned) and the crop.
      corners[k] = Eigen::Vector2d((raw.corners[k][0] - 0.5 + 0.5) / 2.0 - 0.5 + box.x,
                                   (raw.corners[k][1] - 0.5 + 0.5) / 2.0 - 0.5 + box.y);
    }
    return corners;
  }
  return std::nullopt;
}

}  // namespace

std::optional<int> CodeMismatches(const BoardFrame& frame, const cv::Mat& gray, double full_scale,
                                  int id,
                                  const std::function<Eigen::Vector2d(double, double)>& to_image) {
  const target::TargetSpec& spec = frame.spec();
  const target::TagCells cells = target::GetTagCells(spec.family, id, spec.border_bits);
  const auto [row, col] = frame.RowCol(id);
  const double p = frame.pitch(), s = frame.tag_size(), cell = frame.cell();
  std::vector<std::pair<double, int>> samples;  // intensity, expected (1 black)
  for (int r = 0; r < cells.cells; ++r) {
    for (int c = 0; c < cells.cells; ++c) {
      const int expected = cells.at(r, c);
      if (expected < 0) continue;
      const Eigen::Vector2d px = to_image(col * p + (c - cells.offset + 0.5) * cell,
                                          row * p + s - (r - cells.offset + 0.5) * cell);
      const auto v = Sample(gray, px.x(), px.y());
      if (!v) return std::nullopt;
      samples.push_back({*v, expected});
    }
  }
  if (samples.empty()) return std::nullopt;
  // Threshold halfway between the darkest and brightest eighth of the samples.
  std::vector<double> values;
  for (const auto& sv : samples) values.push_back(sv.first);
  std::sort(values.begin(), values.end());
  const double dark = values[values.size() / 8], bright = values[values.size() * 7 / 8];
  if (bright - dark < 0.03 * full_scale) return std::nullopt;
  const double threshold = 0.5 * (dark + bright);
  int mismatches = 0;
  for (const auto& [v, expected] : samples) mismatches += (v < threshold) != (expected == 1);
  return mismatches;
}

int RecoverMissingTags(const BoardFrame& frame, const AprilTagRunner& apriltag, const cv::Mat& gray,
                       const cv::Mat& view8, double full_scale, const RecoveryOptions& options,
                       const CornerRefiner* refiner, TagSet* tags) {
  const target::TargetSpec& spec = frame.spec();
  int recovered = 0;
  if (tags->empty()) return 0;
  bool added = true;
  for (int round = 0; round < 2 * (spec.rows + spec.cols) && added; ++round) {
    added = false;
    for (int id = spec.first_id; id < spec.first_id + spec.tag_count(); ++id) {
      if (tags->count(id)) continue;
      const auto h = frame.NeighbourHomography(*tags, id);
      if (!h) continue;
      // A tag the homography puts partly outside the image (or on a blank region) is not looked
      // for at all: nothing is invented beyond the frame's edge.
      const auto by_homography = [&](double x, double y) { return Apply(*h, x, y); };
      const std::optional<int> mismatches =
          CodeMismatches(frame, gray, full_scale, id, by_homography);
      if (!mismatches) continue;
      FoundTag t;
      t.id = id;
      t.recovered = true;
      auto predicted = [&](const std::function<Eigen::Vector2d(double, double)>& predict) {
        std::array<Eigen::Vector2d, 4> corners;
        for (int k = 0; k < 4; ++k) {
          const cv::Point2d bc = frame.Corner(id, k);
          corners[k] = predict(bc.x, bc.y);
        }
        return corners;
      };
      // The prediction's corners refined on the image's edges, and the cells read again where
      // they put the tag: a prediction a few px off still finds the tag's edges.
      auto refined_prediction = [&](const std::function<Eigen::Vector2d(double, double)>& predict)
          -> std::optional<FoundTag> {
        if (!refiner) return std::nullopt;
        FoundTag guess = t;
        guess.corners = predicted(predict);
        const auto hg = frame.TagHomography(guess);
        if (!hg) return std::nullopt;
        FoundTag better = guess;
        int moved = 0;  // corners that found their edges; the others stay predicted
        for (int k = 0; k < 4; ++k) {
          const auto x = refiner->Refine(guess, *hg, k, std::nullopt, nullptr, nullptr);
          if (!x) continue;
          better.corners[k] = *x;
          ++moved;
        }
        if (moved < 2) return std::nullopt;
        const auto hb = frame.TagHomography(better);
        if (!hb) return std::nullopt;
        const auto by_better = [&](double x, double y) { return Apply(*hb, x, y); };
        const std::optional<int> m = CodeMismatches(frame, gray, full_scale, id, by_better);
        if (!m || *m > options.max_code_mismatches) return std::nullopt;
        return better;
      };
      if (*mismatches <= options.max_code_mismatches) {
        t.corners = predicted(by_homography);
      } else if (const auto better = refined_prediction(by_homography)) {
        t.corners = better->corners;
      } else if (const auto patch = DetectInPatch(frame, apriltag, view8, *h, id)) {
        // The homography is too rough to read the cells (a fisheye bends the grid between
        // neighbours): libapriltag found the tag in the predicted region, enlarged.
        for (int k = 0; k < 4; ++k) t.corners[k] = (*patch)[k];
      } else {
        // Nor could libapriltag: the neighbourhood's smooth map bends with the lens (it needs
        // four found neighbours).
        const std::optional<LocalMap> map = frame.NeighbourhoodMap(*tags, id, false);
        if (!map) continue;
        const auto by_map = [&](double x, double y) { return (*map)(Eigen::Vector2d(x, y)); };
        const std::optional<int> bent = CodeMismatches(frame, gray, full_scale, id, by_map);
        if (bent && *bent <= options.max_code_mismatches) {
          t.corners = predicted(by_map);
        } else if (const auto better = refined_prediction(by_map)) {
          t.corners = better->corners;
        } else {
          continue;
        }
      }
      (*tags)[id] = t;
      added = true;
      ++recovered;
    }
  }
  return recovered;
}

}  // namespace orthocal::detect::internal
