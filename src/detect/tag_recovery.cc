#include "tag_recovery.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>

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

// Tag `id`'s code cells sampled where `to_image` puts them: (intensity, expected: 1 black, 0
// white); nullopt when a cell falls outside the image.
std::optional<std::vector<std::pair<double, int>>> CodeSamples(
    const BoardFrame& frame, const cv::Mat& gray, int id,
    const std::function<Eigen::Vector2d(double, double)>& to_image) {
  const target::TargetSpec& spec = frame.spec();
  const target::TagCells cells = target::GetTagCells(spec.family, id, spec.border_bits);
  const auto [row, col] = frame.RowCol(id);
  const double p = frame.pitch(), s = frame.tag_size(), cell = frame.cell();
  std::vector<std::pair<double, int>> samples;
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
  return samples;
}

}  // namespace

std::optional<int> CodeMismatches(const BoardFrame& frame, const cv::Mat& gray, double full_scale,
                                  int id,
                                  const std::function<Eigen::Vector2d(double, double)>& to_image) {
  const auto samples = CodeSamples(frame, gray, id, to_image);
  if (!samples) return std::nullopt;
  // Threshold halfway between the darkest and brightest eighth of the samples.
  std::vector<double> values;
  for (const auto& sv : *samples) values.push_back(sv.first);
  std::sort(values.begin(), values.end());
  const double dark = values[values.size() / 8], bright = values[values.size() * 7 / 8];
  if (bright - dark < 0.03 * full_scale) return std::nullopt;
  const double threshold = 0.5 * (dark + bright);
  int mismatches = 0;
  for (const auto& [v, expected] : *samples) mismatches += (v < threshold) != (expected == 1);
  return mismatches;
}

namespace {

using ToImage = std::function<Eigen::Vector2d(double, double)>;

// The size of tag `id`'s cells where `to_image` puts them, px (the shorter of two sides).
double CellPixels(const BoardFrame& frame, int id, const ToImage& to_image) {
  const cv::Point2d c0 = frame.Corner(id, 0), c1 = frame.Corner(id, 1), c3 = frame.Corner(id, 3);
  const double cells = target::GetTagCells(frame.spec().family, id, frame.spec().border_bits).cells;
  return std::min((to_image(c1.x, c1.y) - to_image(c0.x, c0.y)).norm(),
                  (to_image(c3.x, c3.y) - to_image(c0.x, c0.y)).norm()) /
         cells;
}

// The image shift, within a cell and a half, that moves `to_image`'s cells of tag `id` onto its
// code with the fewest mismatches (the nearest of equals); nullopt when none reads within
// `max_mismatches`. A grid of 11 × 11 shifts, 0.3 cells apart.
std::optional<Eigen::Vector2d> ShiftOntoCode(const BoardFrame& frame, const cv::Mat& gray,
                                             double full_scale, int id, const ToImage& to_image,
                                             int max_mismatches) {
  const double cell_px = CellPixels(frame, id, to_image);
  if (!(cell_px > 1.0 && cell_px < 200)) return std::nullopt;
  const double step = 0.3 * cell_px, reach = 1.5 * cell_px;
  std::optional<Eigen::Vector2d> best;
  int fewest = max_mismatches + 1;
  double nearest = 1e300;
  for (double dy = -reach; dy <= reach + 1e-9; dy += step) {
    for (double dx = -reach; dx <= reach + 1e-9; dx += step) {
      const Eigen::Vector2d shift(dx, dy);
      const auto m = CodeMismatches(frame, gray, full_scale, id, [&](double x, double y) {
        return Eigen::Vector2d(to_image(x, y) + shift);
      });
      if (!m) continue;
      if (*m < fewest || (*m == fewest && shift.norm() < nearest)) {
        fewest = *m;
        nearest = shift.norm();
        best = shift;
      }
    }
  }
  return best;
}

using Corners = std::array<Eigen::Vector2d, 4>;

// Where the homography of a tag's four corners puts its board points (the corners given back
// when it has none).
ToImage Through(const BoardFrame& frame, int id, const Corners& corners) {
  FoundTag tag;
  tag.id = id;
  tag.corners = corners;
  const std::optional<cv::Matx33d> h = frame.TagHomography(tag);
  if (!h) return [](double, double) { return Eigen::Vector2d(1e300, 1e300); };
  return [h = *h](double x, double y) { return Apply(h, x, y); };
}

// How well the cells sampled where `corners` put tag `id` follow its code: the correlation of
// the samples with the code (1 where every black cell is darker than every white one by the
// same amount); nullopt when a cell falls outside the image.
std::optional<double> CodeCorrelation(const BoardFrame& frame, const cv::Mat& gray, int id,
                                      const Corners& corners) {
  const auto samples = CodeSamples(frame, gray, id, Through(frame, id, corners));
  if (!samples) return std::nullopt;
  double sv = 0, se = 0, svv = 0, see = 0, sve = 0;
  for (const auto& [v, expected] : *samples) {
    const double e = expected == 1 ? -1.0 : 1.0;  // black cells dark
    sv += v, se += e, svv += v * v, see += e * e, sve += v * e;
  }
  const double n = static_cast<double>(samples->size());
  const double cov = sve - sv * se / n, var_v = svv - sv * sv / n, var_e = see - se * se / n;
  if (!(var_v > 0 && var_e > 0)) return std::nullopt;
  return cov / std::sqrt(var_v * var_e);
}

// The four corners moved, each along x and y in steps of half a cell, then a quarter and an
// eighth, while that raises the cells' correlation with the code: a prediction a cell or two off
// and turned or scaled a little is brought onto the tag.
Corners AlignToCode(const BoardFrame& frame, const cv::Mat& gray, int id, Corners corners,
                    double cell_px) {
  std::optional<double> best = CodeCorrelation(frame, gray, id, corners);
  if (!best) return corners;
  for (const double step : {0.5 * cell_px, 0.25 * cell_px, 0.125 * cell_px}) {
    for (int pass = 0; pass < 4; ++pass) {
      bool moved = false;
      for (int k = 0; k < 4; ++k) {
        for (int axis = 0; axis < 2; ++axis) {
          for (const double sign : {1.0, -1.0}) {
            Corners trial = corners;
            trial[k][axis] += sign * step;
            const std::optional<double> c = CodeCorrelation(frame, gray, id, trial);
            if (c && *c > *best + 1e-12) {
              best = c, corners = trial, moved = true;
              break;
            }
          }
        }
      }
      if (!moved) break;
    }
  }
  return corners;
}

// The reads of one missing tag, from a prediction of where its cells are.
class TagReader {
 public:
  TagReader(const BoardFrame& frame, const cv::Mat& gray, double full_scale,
            const RecoveryOptions& options, const CornerRefiner* refiner)
      : frame_(frame), gray_(gray), full_scale_(full_scale), options_(options), refiner_(refiner) {}

  std::optional<int> Mismatches(int id, const ToImage& predict) const {
    return CodeMismatches(frame_, gray_, full_scale_, id, predict);
  }

  Corners Predicted(int id, const ToImage& predict) const {
    Corners corners;
    for (int k = 0; k < 4; ++k) {
      const cv::Point2d bc = frame_.Corner(id, k);
      corners[k] = predict(bc.x, bc.y);
    }
    return corners;
  }

  // The prediction's corners refined on the image's edges, and the cells read again where they
  // put the tag: a prediction a few px off still finds the tag's edges.
  std::optional<Corners> Refined(int id, const ToImage& predict) const {
    if (!refiner_) return std::nullopt;
    FoundTag guess;
    guess.id = id;
    guess.recovered = true;
    guess.corners = Predicted(id, predict);
    const auto hg = frame_.TagHomography(guess);
    if (!hg) return std::nullopt;
    FoundTag better = guess;
    int moved = 0;  // corners that found their edges; the others stay predicted
    for (int k = 0; k < 4; ++k) {
      const auto x = refiner_->Refine(guess, *hg, k, std::nullopt, nullptr, nullptr);
      if (!x) continue;
      better.corners[k] = *x;
      ++moved;
    }
    if (moved < 2) return std::nullopt;
    const std::optional<int> m = Mismatches(id, Through(frame_, id, better.corners));
    if (!m || *m > options_.max_code_mismatches) return std::nullopt;
    return better.corners;
  }

  // Read where `predict` puts the cells (`mismatches`: their count there, when already known),
  // or else refined from there.
  std::optional<Corners> Read(int id, const ToImage& predict,
                              std::optional<int> mismatches = std::nullopt) const {
    const std::optional<int> m = mismatches ? mismatches : Mismatches(id, predict);
    if (m && *m <= options_.max_code_mismatches) return Predicted(id, predict);
    return Refined(id, predict);
  }

 private:
  const BoardFrame& frame_;
  const cv::Mat& gray_;
  double full_scale_;
  const RecoveryOptions& options_;
  const CornerRefiner* refiner_;
};

}  // namespace

int RecoverMissingTags(const BoardFrame& frame, const AprilTagRunner& apriltag, const cv::Mat& gray,
                       const cv::Mat& view8, double full_scale, const RecoveryOptions& options,
                       const CornerRefiner* refiner, TagSet* tags) {
  const target::TargetSpec& spec = frame.spec();
  if (tags->empty()) return 0;
  const TagReader reader(frame, gray, full_scale, options, refiner);
  // The reads in the order they are tried: the neighbours' homography (read, refined), libapriltag
  // on the predicted region, the neighbourhood's smooth map, which bends with the lens (3 × 3
  // tags, then 5 × 5: it needs four found neighbours).
  const auto read = [&](int id, const cv::Matx33d& h, int mismatches) -> std::optional<Corners> {
    if (const auto c = reader.Read(
            id, [&](double x, double y) { return Apply(h, x, y); }, mismatches))
      return c;
    // The homography is too rough to read the cells (a fisheye bends the grid between
    // neighbours): libapriltag in the predicted region, enlarged.
    if (const auto patch = DetectInPatch(frame, apriltag, view8, h, id)) return patch;
    for (int radius = 1; radius <= 2; ++radius) {
      const std::optional<LocalMap> map = frame.NeighbourhoodMap(*tags, id, false, radius);
      if (!map) continue;
      if (const auto c =
              reader.Read(id, [&](double x, double y) { return (*map)(Eigen::Vector2d(x, y)); }))
        return c;
    }
    return std::nullopt;
  };
  // The last resort, once the other reads add nothing: the map is a few px off at the board's
  // corners, where it extrapolates, so the cells are read where it is shifted to fit them best
  // (held to half the mismatches, since the search tried 121 places), and refined from there.
  const auto read_shifted = [&](int id) -> std::optional<Corners> {
    // Of the two neighbourhoods' reads, the refined one with the fewest cells wrong.
    std::optional<Corners> best;
    std::pair<bool, int> best_score{false, 0};  // (refined, −mismatches): larger is better
    for (int radius = 1; radius <= 2; ++radius) {
      const std::optional<LocalMap> map = frame.NeighbourhoodMap(*tags, id, false, radius);
      if (!map) continue;
      const auto by_map = [&](double x, double y) { return (*map)(Eigen::Vector2d(x, y)); };
      const auto shift =
          ShiftOntoCode(frame, gray, full_scale, id, by_map, options.max_code_mismatches / 2);
      if (!shift) continue;
      const auto by_shifted = [&](double x, double y) {
        return Eigen::Vector2d(by_map(x, y) + *shift);
      };
      const Corners aligned = AlignToCode(frame, gray, id, reader.Predicted(id, by_shifted),
                                          CellPixels(frame, id, by_shifted));
      const std::optional<Corners> refined = reader.Refined(id, Through(frame, id, aligned));
      const Corners corners = refined ? *refined : aligned;
      const std::optional<int> m = reader.Mismatches(id, Through(frame, id, corners));
      if (!m || (!refined && *m > options.max_code_mismatches / 2)) continue;
      const std::pair<bool, int> score{refined.has_value(), -*m};
      if (!best || score > best_score) best = corners, best_score = score;
    }
    return best;
  };
  // Rounds of the reads while they add tags, so that the grid grows outward from what was found;
  // then a round of the shifted read, which ends at the first tag it adds (the other reads go
  // first from the grid that tag grew).
  int recovered = 0;
  bool shifting = false;
  for (int round = 0; round < 2 * spec.tag_count() + 2; ++round) {
    bool added = false;
    for (int id = spec.first_id; id < spec.first_id + spec.tag_count() && !(added && shifting);
         ++id) {
      if (tags->count(id)) continue;
      const auto h = frame.NeighbourHomography(*tags, id);
      if (!h) continue;
      // A tag the homography puts partly outside the image (or on a blank region) is not looked
      // for at all: nothing is invented beyond the frame's edge.
      const std::optional<int> mismatches =
          reader.Mismatches(id, [&](double x, double y) { return Apply(*h, x, y); });
      if (!mismatches) continue;
      const std::optional<Corners> corners =
          shifting ? read_shifted(id) : read(id, *h, *mismatches);
      if (!corners) continue;
      FoundTag t;
      t.id = id;
      t.recovered = true;
      t.corners = *corners;
      (*tags)[id] = t;
      added = true;
      ++recovered;
    }
    if (shifting && !added) break;
    shifting = !added;
  }
  return recovered;
}

}  // namespace orthocal::detect::internal
