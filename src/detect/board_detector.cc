#include "orthocal/detect/board_detector.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <map>
#include <mutex>
#include <set>

#include <Eigen/Dense>
#include <apriltag/apriltag.h>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "orthocal/core/error.h"

namespace orthocal::detect {
namespace {

// Bilinear sample of a CV_32F image; nullopt outside it.
std::optional<double> Sample(const cv::Mat& im, double x, double y) {
  if (!(x >= 0 && y >= 0 && x <= im.cols - 1.001 && y <= im.rows - 1.001)) return std::nullopt;
  const int x0 = static_cast<int>(x), y0 = static_cast<int>(y);
  const double fx = x - x0, fy = y - y0;
  const float* r0 = im.ptr<float>(y0);
  const float* r1 = im.ptr<float>(y0 + 1);
  return (1 - fy) * ((1 - fx) * r0[x0] + fx * r0[x0 + 1]) + fy * ((1 - fx) * r1[x0] + fx * r1[x0 + 1]);
}

Eigen::Vector2d Apply(const cv::Matx33d& h, double x, double y) {
  const double w = h(2, 0) * x + h(2, 1) * y + h(2, 2);
  return {(h(0, 0) * x + h(0, 1) * y + h(0, 2)) / w, (h(1, 0) * x + h(1, 1) * y + h(1, 2)) / w};
}

// Least-squares homography board → image from point pairs (at least 4).
std::optional<cv::Matx33d> FitHomography(const std::vector<cv::Point2d>& board,
                                         const std::vector<cv::Point2d>& image) {
  if (board.size() < 4) return std::nullopt;
  const cv::Mat h = cv::findHomography(board, image, 0);
  if (h.empty()) return std::nullopt;
  return cv::Matx33d(h);
}

// The detection image: 8-bit, stretched between robust percentiles for 16-bit input.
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

struct Tag {
  int id = 0;
  Eigen::Vector2d corners[4];  // OpenCV convention
  bool recovered = false;
};

// A polynomial w = b0 + b1 t + b2 t² fitted to edge points in an edge-aligned frame.
struct EdgeCurve {
  Eigen::Vector2d origin, along, normal;
  Eigen::Vector3d b = Eigen::Vector3d::Zero();
  Eigen::Vector2d Point(double t) const { return origin + t * along + (b[0] + t * (b[1] + t * b[2])) * normal; }
  Eigen::Vector2d Tangent(double t) const { return (along + (b[1] + 2 * t * b[2]) * normal).normalized(); }
};

// Where a smooth map predicts pixel(at), from the (board, pixel) pairs of nearby points: a
// quadratic in board coordinates, fitted, cleared of the pairs it does not explain, and fitted
// again. `scale` is the board distance that maps to one unit. nullopt with too few pairs.
std::optional<Eigen::Vector2d> PredictLocally(const std::vector<cv::Point2d>& board,
                                              const std::vector<cv::Point2d>& pixel,
                                              const Eigen::Vector2d& at, double scale) {
  std::vector<int> use(board.size());
  for (size_t i = 0; i < use.size(); ++i) use[i] = static_cast<int>(i);
  Eigen::Matrix<double, 10, 2> coef;
  for (int round = 0; round < 2; ++round) {
    if (use.size() < 16) return std::nullopt;
    Eigen::MatrixXd a(use.size(), 10), b(use.size(), 2);
    for (size_t i = 0; i < use.size(); ++i) {
      const Eigen::Vector2d u = (Eigen::Vector2d(board[use[i]].x, board[use[i]].y) - at) / scale;
      a.row(i) << 1, u.x(), u.y(), u.x() * u.x(), u.x() * u.y(), u.y() * u.y(), u.x() * u.x() * u.x(),
          u.x() * u.x() * u.y(), u.x() * u.y() * u.y(), u.y() * u.y() * u.y();
      b.row(i) << pixel[use[i]].x, pixel[use[i]].y;
    }
    coef = a.colPivHouseholderQr().solve(b);
    if (round == 1) break;
    const Eigen::VectorXd r = (a * coef - b).rowwise().norm();
    std::vector<double> sorted(r.data(), r.data() + r.size());
    std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
    const double limit = std::max(0.2, 4.0 * sorted[sorted.size() / 2]);
    std::vector<int> keep;
    for (size_t i = 0; i < use.size(); ++i) {
      if (r[i] <= limit) keep.push_back(use[i]);
    }
    use = keep;
  }
  return Eigen::Vector2d(coef(0, 0), coef(0, 1));
}

}  // namespace

struct BoardDetector::Impl {
  std::string family_name;
  int border_bits = 1;
  std::mutex mutex;
  std::vector<apriltag_detector_t*> all, idle;
  // One family object per detector: libapriltag keeps its decoding table in the family, so a
  // family shared by two detectors would have its table replaced (and leaked) by the second.
  std::vector<std::shared_ptr<apriltag_family>> families;

  ~Impl() {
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
      std::shared_ptr<apriltag_family> family = target::CreateDetectionFamily(family_name, border_bits);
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

BoardDetector::BoardDetector(const target::BoardGeometry& board, DetectorOptions options)
    : board_(board), options_(options), impl_(std::make_unique<Impl>()) {
  impl_->family_name = board.spec().family;
  impl_->border_bits = board.spec().border_bits;
  target::GetTagFamily(impl_->family_name);  // an unknown family fails here, not in a worker
}

BoardDetector::~BoardDetector() = default;

std::vector<RawTag> BoardDetector::DetectRaw(const cv::Mat& gray8, double quad_decimate,
                                             bool refine_edges) const {
  if (gray8.type() != CV_8UC1) throw InputError("DetectRaw needs an 8-bit gray image");
  apriltag_detector_t* td = impl_->Acquire(quad_decimate, refine_edges);
  image_u8_t im = {gray8.cols, gray8.rows, static_cast<int32_t>(gray8.step), const_cast<uint8_t*>(gray8.data)};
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
  impl_->Release(td);
  std::sort(out.begin(), out.end(), [](const RawTag& a, const RawTag& b) { return a.id < b.id; });
  return out;
}

ImageDetection BoardDetector::Detect(const cv::Mat& image) const {
  if (image.channels() != 1 || (image.depth() != CV_8U && image.depth() != CV_16U)) {
    throw InputError("detection needs an 8- or 16-bit gray image");
  }
  const target::TargetSpec& spec = board_.spec();
  const double s = spec.tag_size, p = spec.pitch(), cell = board_.cell_size();
  cv::Mat gray;  // float copy of the original intensities, for sampling and refinement
  image.convertTo(gray, CV_32F);
  const double full_scale = image.depth() == CV_16U ? 65535.0 : 255.0;
  ImageDetection result;

  // 1–2. libapriltag, ids checked against the board.
  std::map<int, Tag> tags;
  // Multi-scale: full resolution keeps small tags; decimation finds tags in noisy or soft images
  // (fisheye frames) that full resolution misses. Later scales only add ids not yet found.
  const cv::Mat view = EightBitView(image);
  std::set<int> seen_ids, rejected_ids;
  for (double decimate : {options_.quad_decimate, 2.0, 3.0}) {
    if (static_cast<int>(seen_ids.size()) >= spec.tag_count()) break;
    if (decimate < options_.quad_decimate) continue;
    std::map<int, int> count;
    const std::vector<RawTag> raws = DetectRaw(view, decimate, true);
    for (const RawTag& raw : raws) ++count[raw.id];
    for (const RawTag& raw : raws) {
      if (seen_ids.count(raw.id) || rejected_ids.count(raw.id)) continue;
      if (!board_.HasTag(raw.id)) {
        rejected_ids.insert(raw.id);
        result.rejections.push_back({raw.id, "id not on the target"});
        continue;
      }
      if (count[raw.id] > 1) {
        rejected_ids.insert(raw.id);
        result.rejections.push_back({raw.id, "detected twice"});
        continue;
      }
      Tag t;
      t.id = raw.id;
      for (int k = 0; k < 4; ++k) t.corners[k] = {raw.corners[k][0] - 0.5, raw.corners[k][1] - 0.5};
      tags[raw.id] = t;
      seen_ids.insert(raw.id);
    }
  }
  auto board_corner = [&](int id, int k) {
    const target::BoardCorner c = board_.Corner(id, k);
    return cv::Point2d(c.x, c.y);
  };
  auto tag_homography = [&](const Tag& t) {
    std::vector<cv::Point2d> b, i;
    for (int k = 0; k < 4; ++k) {
      b.push_back(board_corner(t.id, k));
      i.emplace_back(t.corners[k].x(), t.corners[k].y());
    }
    return FitHomography(b, i);
  };
  auto tag_pixels = [&](const Tag& t) { return (t.corners[0] - t.corners[2]).norm() / std::sqrt(2.0); };
  auto row_col = [&](int id) { return std::pair<int, int>((id - spec.first_id) / spec.cols, (id - spec.first_id) % spec.cols); };
  auto id_at = [&](int row, int col) { return spec.first_id + row * spec.cols + col; };
  auto neighbours = [&](int id) {
    std::vector<int> out;
    const auto [row, col] = row_col(id);
    for (int dr = -1; dr <= 1; ++dr) {
      for (int dc = -1; dc <= 1; ++dc) {
        if ((dr || dc) && row + dr >= 0 && row + dr < spec.rows && col + dc >= 0 && col + dc < spec.cols) {
          out.push_back(id_at(row + dr, col + dc));
        }
      }
    }
    return out;
  };
  // A tag whose corners no detected neighbour predicts is a mis-decode or a reflection.
  {
    std::vector<int> reject;
    for (const auto& [id, t] : tags) {
      const auto h = tag_homography(t);
      int seen = 0, agree = 0;
      for (int n : neighbours(id)) {
        const auto it = tags.find(n);
        if (it == tags.end()) continue;
        ++seen;
        double worst = 0;
        if (h) {
          for (int k = 0; k < 4; ++k) {
            const cv::Point2d b = board_corner(n, k);
            worst = std::max(worst, (Apply(*h, b.x, b.y) - it->second.corners[k]).norm());
          }
        }
        agree += h && worst < 0.6 * tag_pixels(t);  // generous: a fisheye bends one pitch away
      }
      if (!h || (seen >= 2 && agree == 0)) reject.push_back(id);
    }
    for (int id : reject) {
      tags.erase(id);
      result.rejections.push_back({id, "geometry disagrees with its neighbours"});
    }
  }

  // The board → image homography of the found tags around `id` (nullopt with none).
  // The board and image corners of the found tags around `id`.
  auto neighbour_corners = [&](int id, std::vector<cv::Point2d>* b, std::vector<cv::Point2d>* i) {
    for (int n : neighbours(id)) {
      const auto it = tags.find(n);
      if (it == tags.end()) continue;
      for (int k = 0; k < 4; ++k) {
        b->push_back(board_corner(n, k));
        i->emplace_back(it->second.corners[k].x(), it->second.corners[k].y());
      }
    }
  };
  // Their board → image homography (nullopt with none).
  auto neighbour_homography = [&](int id) {
    std::vector<cv::Point2d> b, i;
    neighbour_corners(id, &b, &i);
    return FitHomography(b, i);
  };

  // libapriltag on the region where tag `id` should be, upsampled 2×; its corners in the image
  // (OpenCV convention), or nullopt.
  auto DetectInPatch = [&](const cv::Mat& view8, const cv::Matx33d& h, int id) -> std::optional<std::array<Eigen::Vector2d, 4>> {
    double x0 = 1e300, y0 = 1e300, x1 = -1e300, y1 = -1e300;
    for (int k = 0; k < 4; ++k) {
      const cv::Point2d bc = board_corner(id, k);
      const Eigen::Vector2d q = Apply(h, bc.x, bc.y);
      x0 = std::min(x0, q.x()), y0 = std::min(y0, q.y()), x1 = std::max(x1, q.x()), y1 = std::max(y1, q.y());
    }
    const double margin = 0.6 * std::max(x1 - x0, y1 - y0);
    const cv::Rect box = cv::Rect(cv::Point(static_cast<int>(x0 - margin), static_cast<int>(y0 - margin)),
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
      const auto [row, col] = row_col(id);
      const double g = spec.gap();
      for (int cy = row; cy <= row + 1; ++cy) {
        for (int cx = col; cx <= col + 1; ++cx) {
          const double sx0 = cx * p - g, sy0 = cy * p - g;
          std::vector<cv::Point> polygon;
          for (const auto& [ux, uy] : {std::pair<double, double>{0, 0}, {1, 0}, {1, 1}, {0, 1}}) {
            // 1.5 × the square about its centre: the prediction is rough, and a sliver of square
            // left touching the tag would merge them again.
            const double bx = sx0 + g * (0.5 + 1.5 * (ux - 0.5)), by = sy0 + g * (0.5 + 1.5 * (uy - 0.5));
            const Eigen::Vector2d q = Apply(h, bx, by);
            polygon.emplace_back(static_cast<int>(std::lround(q.x() - box.x)), static_cast<int>(std::lround(q.y() - box.y)));
          }
          cv::fillConvexPoly(patch, polygon, cv::Scalar(white), cv::LINE_8);
        }
      }
    }
    cv::resize(patch, patch, cv::Size(), 2.0, 2.0, cv::INTER_CUBIC);
    for (const RawTag& raw : DetectRaw(patch, 1.0, true)) {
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
  };

  // 3. Second pass: predict each missing tag from its found neighbours, and check its code.
  if (options_.second_pass && !tags.empty()) {
    bool added = true;
    for (int round = 0; round < 2 * (spec.rows + spec.cols) && added; ++round) {
      added = false;
      for (int id = spec.first_id; id < spec.first_id + spec.tag_count(); ++id) {
        if (tags.count(id)) continue;
        const auto h = neighbour_homography(id);
        if (!h) continue;
        const target::TagCells cells = target::GetTagCells(spec.family, id, spec.border_bits);
        const auto [row, col] = row_col(id);
        std::vector<std::pair<double, int>> samples;  // intensity, expected (1 black)
        bool inside = true;
        for (int r = 0; r < cells.cells && inside; ++r) {
          for (int c = 0; c < cells.cells && inside; ++c) {
            const int expected = cells.at(r, c);
            if (expected < 0) continue;
            const double bx = col * p + (c - cells.offset + 0.5) * cell;
            const double by = row * p + s - (r - cells.offset + 0.5) * cell;
            const Eigen::Vector2d px = Apply(*h, bx, by);
            const auto v = Sample(gray, px.x(), px.y());
            if (!v) inside = false;
            else samples.push_back({*v, expected});
          }
        }
        if (!inside || samples.empty()) continue;
        // Threshold halfway between the darkest and brightest quarter of the samples.
        std::vector<double> values;
        for (const auto& sv : samples) values.push_back(sv.first);
        std::sort(values.begin(), values.end());
        const double dark = values[values.size() / 8], bright = values[values.size() * 7 / 8];
        if (bright - dark < 0.03 * full_scale) continue;
        const double threshold = 0.5 * (dark + bright);
        int mismatches = 0;
        for (const auto& [v, expected] : samples) mismatches += (v < threshold) != (expected == 1);
        Tag t;
        t.id = id;
        t.recovered = true;
        if (mismatches <= options_.max_code_mismatches) {
          for (int k = 0; k < 4; ++k) {
            const cv::Point2d bc = board_corner(id, k);
            t.corners[k] = Apply(*h, bc.x, bc.y);
          }
        } else {
          // The prediction is too rough to read the cells (a fisheye bends the grid between
          // neighbours): look for the tag with libapriltag in the predicted region, enlarged.
          const auto found = DetectInPatch(view, *h, id);
          if (!found) continue;
          for (int k = 0; k < 4; ++k) t.corners[k] = (*found)[k];
        }
        tags[id] = t;
        added = true;
        ++result.tags_recovered;
      }
    }
  }

  // 4. Subpixel refinement on the original intensities.
  // delta: the tag's edge shift towards white (from edges seen with both polarities), applied to
  // edges seen with one; deltas collects the shifts this call measures.
  auto refine_corner = [&](const Tag& t, const cv::Matx33d& h, int k, Eigen::Vector2d* out,
                           std::optional<double> delta, std::vector<double>* deltas) {
    const cv::Point2d c = board_corner(t.id, k);
    const Eigen::Vector2d start = Apply(h, c.x, c.y);
    // The two edges leaving corner k, towards corners k+1 and k−1, in board directions.
    const cv::Point2d next = board_corner(t.id, (k + 1) % 4), prev = board_corner(t.id, (k + 3) % 4);
    const Eigen::Vector2d dirs[2] = {Eigen::Vector2d(next.x - c.x, next.y - c.y).normalized(),
                                     Eigen::Vector2d(prev.x - c.x, prev.y - c.y).normalized()};
    const double px_per_cell = (Apply(h, c.x + cell, c.y) - start).norm();
    const target::TagCells cells = target::GetTagCells(spec.family, t.id, spec.border_bits);
    if (!(px_per_cell > 1.2)) return false;  // too small to refine reliably
    // Along the edge: with corner squares, 2.4 cells each side of the corner; without, most of
    // the tag's side, so that the fit interpolates the corner rather than extrapolating to it.
    const double reach = spec.corner_squares ? 2.4 : cells.border_cells - 0.6;
    const double square = spec.corner_squares ? 0.9 * spec.gap() / cell : 0.0;
    const double search = std::clamp(0.45 * px_per_cell, 1.5, 4.0);
    EdgeCurve curves[2];
    const auto [trow, tcol] = row_col(t.id);
    // Is the tag cell that contains board point (bx, by) white?
    auto white_cell = [&](double bx, double by) {
      const int cc = static_cast<int>(std::floor((bx - tcol * p) / cell)) + cells.offset;
      const int rr = static_cast<int>(std::floor((trow * p + s - by) / cell)) + cells.offset;
      return cc >= 0 && rr >= 0 && cc < cells.cells && rr < cells.cells && cells.at(rr, cc) == 0;
    };
    const int border = cells.offset == 0 ? (spec.border_bits == 2 ? 2 : 1) : 1;
    // The tag's black and white levels, each a plane in the image (vignetting varies across a
    // tag): black at the centres of the border's outer ring of cells, white in the gap beside
    // each side, away from the corners. Their mean is each edge point's threshold. The ends of
    // an edge's own profile would be biased where the border is thin: a 1-bit border is one cell,
    // and its far edge's blur reaches into the profile.
    std::optional<Eigen::Vector3d> black_plane, white_plane;
    {
      auto fit_plane = [](const std::vector<Eigen::Vector3d>& pts) -> std::optional<Eigen::Vector3d> {
        if (pts.size() < 8) return std::nullopt;
        Eigen::MatrixXd a(pts.size(), 3);
        Eigen::VectorXd b(pts.size());
        for (size_t i = 0; i < pts.size(); ++i) {
          a.row(i) << 1.0, pts[i].x(), pts[i].y();
          b[i] = pts[i].z();
        }
        return Eigen::Vector3d(a.colPivHouseholderQr().solve(b));
      };
      std::vector<Eigen::Vector3d> black, white;
      const int n = cells.border_cells;
      for (int r = 0; r < n; ++r) {
        for (int q = 0; q < n; ++q) {
          if (r != 0 && r != n - 1 && q != 0 && q != n - 1) continue;
          const double bx = tcol * p + (q + 0.5) * cell, by = trow * p + s - (r + 0.5) * cell;
          const Eigen::Vector2d px = Apply(h, bx, by);
          if (const auto v = Sample(gray, px.x(), px.y())) black.emplace_back(px.x(), px.y(), *v);
        }
      }
      const double out = std::min(0.5 * spec.gap(), cell);
      for (int side = 0; side < 4; ++side) {
        for (double u = 1.5 * cell; u <= s - 1.5 * cell + 1e-9; u += cell) {
          const double bx = tcol * p + (side == 0 ? u : side == 1 ? s + out : side == 2 ? u : -out);
          const double by = trow * p + (side == 0 ? -out : side == 1 ? u : side == 2 ? s + out : u);
          const Eigen::Vector2d px = Apply(h, bx, by);
          if (const auto v = Sample(gray, px.x(), px.y())) white.emplace_back(px.x(), px.y(), *v);
        }
      }
      black_plane = fit_plane(black);
      white_plane = fit_plane(white);
    }
    for (int e = 0; e < 2; ++e) {
      const Eigen::Vector2d d = dirs[e], inward = dirs[1 - e];
      const Eigen::Vector2d along_img = (Apply(h, c.x + d.x() * cell, c.y + d.y() * cell) - start).normalized();
      EdgeCurve& curve = curves[e];
      curve.origin = start;
      curve.along = along_img;
      curve.normal = Eigen::Vector2d(-along_img.y(), along_img.x());
      // Edge samples: the tag's outer edge (black inside), the corner square's edge continuing it
      // (black on the other side), and the border's inner edge where a white cell follows it
      // (black outside, a known border width away). Under blur and a nonlinear response every
      // edge appears shifted towards its white side by the same δ, which the fit estimates from
      // the opposite polarities, so that b0 is the true edge.
      struct Candidate {
        double t;        // cells along d
        double depth;    // cells along `inward`
        int black_side;  // +1: black towards `inward`
      };
      std::vector<Candidate> candidates;
      const double step_cells = std::max(0.1, std::min(0.3, 1.0 / px_per_cell));  // about 1 px apart
      for (double tc = 0.6; tc <= reach + 1e-9; tc += step_cells) candidates.push_back({tc, 0.0, +1});
      for (double tc = 0.6; tc <= std::min(reach, square) + 1e-9; tc += step_cells) candidates.push_back({-tc, 0.0, -1});
      for (double tc = border + 0.4; tc <= std::max(reach, border + 2.0) + 1e-9; tc += step_cells) {
        const double bx = c.x + d.x() * tc * cell + inward.x() * (border + 0.5) * cell;
        const double by = c.y + d.y() * tc * cell + inward.y() * (border + 0.5) * cell;
        // Away from the ends of a white run, where the inner edge turns a corner.
        const double ax = d.x() * 0.4 * cell, ay = d.y() * 0.4 * cell;
        if (white_cell(bx, by) && white_cell(bx - ax, by - ay) && white_cell(bx + ax, by + ay)) {
          candidates.push_back({tc, static_cast<double>(border), -1});
        }
      }
      std::vector<Eigen::Vector2d> points;
      std::vector<double> polarity, offset;
      for (const Candidate& cand : candidates) {
        const double bx = c.x + d.x() * cand.t * cell + inward.x() * cand.depth * cell;
        const double by = c.y + d.y() * cand.t * cell + inward.y() * cand.depth * cell;
        const Eigen::Vector2d q = Apply(h, bx, by);
        const Eigen::Vector2d q_in = Apply(h, bx + inward.x() * cell, by + inward.y() * cell);
        const Eigen::Vector2d nq = (q_in - q).normalized();  // across the edge, towards `inward`
        const double local_search = cand.depth > 0 ? std::min(search, 0.45 * (q_in - q).norm()) : search;
        const int steps = static_cast<int>(std::ceil(local_search / 0.2));
        std::vector<double> prof;
        bool ok = true;
        // Each profile value averages three samples spread 0.4 px along the edge.
        const Eigen::Vector2d spread = 0.4 * Eigen::Vector2d(-nq.y(), nq.x());
        for (int i = -steps; i <= steps && ok; ++i) {
          const Eigen::Vector2d x = q + (i * 0.2) * nq;
          const auto v0 = Sample(gray, x.x(), x.y());
          const auto v1 = Sample(gray, x.x() - spread.x(), x.y() - spread.y());
          const auto v2 = Sample(gray, x.x() + spread.x(), x.y() + spread.y());
          if (!v0 || !v1 || !v2) ok = false;
          else prof.push_back((*v0 + *v1 + *v2) / 3.0);
        }
        if (!ok || prof.size() < 7) continue;
        const double lo_end = (prof[0] + prof[1] + prof[2]) / 3.0;
        const double hi_end = (prof[prof.size() - 1] + prof[prof.size() - 2] + prof[prof.size() - 3]) / 3.0;
        // The black side must be where the board says it is.
        if ((cand.black_side > 0) != (hi_end < lo_end)) continue;
        if (std::abs(hi_end - lo_end) < 0.05 * full_scale) continue;
        double mid = 0.5 * (lo_end + hi_end);
        if (black_plane && white_plane) {
          const Eigen::Vector3d at(1.0, q.x(), q.y());
          mid = 0.5 * (at.dot(*black_plane) + at.dot(*white_plane));
        }
        double best = 1e9;
        for (size_t i = 0; i + 1 < prof.size(); ++i) {
          const double a = prof[i] - mid, b = prof[i + 1] - mid;
          if ((a <= 0) != (b <= 0) && a != b) {
            const double pos = (static_cast<double>(i) - steps + a / (a - b)) * 0.2;
            if (std::abs(pos) < std::abs(best)) best = pos;
          }
        }
        if (std::abs(best) > local_search) continue;
        points.push_back(q + best * nq);
        const double towards_black = cand.black_side * nq.dot(curve.normal);
        polarity.push_back(towards_black > 0 ? 1.0 : -1.0);
        // Where this sample's edge lies relative to the outer edge, across it, in px.
        const Eigen::Vector2d q_outer = Apply(h, c.x + d.x() * cand.t * cell, c.y + d.y() * cand.t * cell);
        offset.push_back((q - q_outer).dot(curve.normal));
      }
      if (points.size() < 4) return false;
      bool both = false;  // fit δ here, where both polarities are seen
      for (size_t i = 1; i < polarity.size(); ++i) both = both || polarity[i] != polarity[0];
      // A line where the corner squares continue the edge through the corner, so that the fit
      // interpolates it: the curvature over ±2.4 cells costs less than a quadratic's noise there
      // (simulated 2-bit grid, noise 1.5 DN: 0.051 -> 0.036 px RMS). A quadratic where the
      // corner is extrapolated from one side, over most of the tag's side.
      const int order = !spec.corner_squares && points.size() >= 7 ? 2 : 1;
      const int cols = order + 1 + (both ? 1 : 0);
      Eigen::MatrixXd a(points.size(), cols);
      Eigen::VectorXd w(points.size());
      for (size_t i = 0; i < points.size(); ++i) {
        const double tt = (points[i] - start).dot(curve.along);
        a(i, 0) = 1;
        a(i, 1) = tt;
        if (order == 2) a(i, 2) = tt * tt;
        if (both) a(i, cols - 1) = polarity[i];
        w[i] = (points[i] - start).dot(curve.normal) - offset[i];
        if (!both && delta) w[i] -= *delta * polarity[i];
      }
      Eigen::VectorXd b = a.colPivHouseholderQr().solve(w);
      // Once more without the points the first fit does not explain (a neighbouring structure
      // caught by the search, a noise spike).
      {
        const Eigen::VectorXd r = (a * b - w).cwiseAbs();
        std::vector<double> sorted(r.data(), r.data() + r.size());
        std::sort(sorted.begin(), sorted.end());
        const double limit = std::max(0.05, 3.0 * 1.4826 * sorted[sorted.size() / 2]);
        std::vector<int> keep;
        for (int i = 0; i < r.size(); ++i) {
          if (r[i] <= limit) keep.push_back(i);
        }
        if (static_cast<int>(keep.size()) >= cols + 2 && keep.size() < static_cast<size_t>(r.size())) {
          Eigen::MatrixXd a2(keep.size(), cols);
          Eigen::VectorXd w2(keep.size());
          for (size_t i = 0; i < keep.size(); ++i) {
            a2.row(i) = a.row(keep[i]);
            w2[i] = w[keep[i]];
          }
          b = a2.colPivHouseholderQr().solve(w2);
        }
      }
      curve.b.setZero();
      curve.b.head(order + 1) = b.head(order + 1);
      if (both && deltas) deltas->push_back(b[cols - 1]);
    }
    // Where the two curves meet: intersect their tangents, re-take the tangents there, repeat.
    double t0 = 0, t1 = 0;
    Eigen::Vector2d x = start;
    for (int it = 0; it < 5; ++it) {
      const Eigen::Vector2d p0 = curves[0].Point(t0), d0 = curves[0].Tangent(t0);
      const Eigen::Vector2d p1 = curves[1].Point(t1), d1 = curves[1].Tangent(t1);
      Eigen::Matrix2d m;
      m << d0, -d1;
      if (std::abs(m.determinant()) < 1e-6) return false;
      const Eigen::Vector2d st = m.inverse() * (p1 - p0);
      x = p0 + st[0] * d0;
      t0 = (x - curves[0].origin).dot(curves[0].along);
      t1 = (x - curves[1].origin).dot(curves[1].along);
    }
    if ((x - start).norm() > 0.6 * px_per_cell + 1.0) return false;
    *out = x;
    return true;
  };

  // Twice over all tags: first from libapriltag's corners, then from the refined ones.
  std::map<int, std::array<bool, 4>> refined;
  for (auto& [id, t] : tags) refined[id] = {false, false, false, false};
  if (options_.refine) {
    std::map<int, double> tag_delta;
    std::optional<double> image_delta;
    for (int pass = 0; pass < 2; ++pass) {
      std::vector<double> all_deltas;
      for (auto& [id, t] : tags) {
        const auto h = tag_homography(t);
        if (!h) continue;
        // Edges seen with both polarities fit their own δ; the others take the tag's median from
        // the first pass, or the image's. (One δ for the whole image is better with a linear
        // response, worse under gamma 2.2: measured on the simulator, see docs/detection.md.)
        std::optional<double> delta;
        if (pass == 1) delta = tag_delta.count(id) ? std::optional<double>(tag_delta[id]) : image_delta;
        std::vector<double> deltas;
        // The homography of the neighbours' corners, to repair a corner libapriltag misplaced.
        const std::optional<cv::Matx33d> neighbour_h = pass == 0 ? neighbour_homography(id) : std::nullopt;
        Eigen::Vector2d next[4];
        for (int k = 0; k < 4; ++k) {
          bool& ok = refined[id][k];
          ok = refine_corner(t, *h, k, &next[k], delta, &deltas);
          if (!ok && neighbour_h) {
            // libapriltag sometimes puts one corner of a quad on a corner square's far corner;
            // start again from where the neighbours put it, with this tag's other corners.
            Tag moved = t;
            const cv::Point2d bc = board_corner(id, k);
            moved.corners[k] = Apply(*neighbour_h, bc.x, bc.y);
            if (const auto hm = tag_homography(moved)) ok = refine_corner(moved, *hm, k, &next[k], delta, nullptr);
          }
          if (!ok) next[k] = t.corners[k];
        }
        for (int k = 0; k < 4; ++k) t.corners[k] = next[k];
        if (pass == 0 && !deltas.empty()) {
          all_deltas.insert(all_deltas.end(), deltas.begin(), deltas.end());
          std::nth_element(deltas.begin(), deltas.begin() + deltas.size() / 2, deltas.end());
          tag_delta[id] = deltas[deltas.size() / 2];
        }
      }
      if (!all_deltas.empty()) {
        std::nth_element(all_deltas.begin(), all_deltas.begin() + all_deltas.size() / 2, all_deltas.end());
        image_delta = all_deltas[all_deltas.size() / 2];
      }
    }
  }
  // 5. Each corner against a smooth map of its neighbours' (the 3×3 tags around it; a cubic in
  // board coordinates interpolates it to about 0.2 px under strong barrel distortion). A corner
  // far from it locked onto the wrong structure: it is refined again from the prediction, and
  // dropped if that fails too. A wrong corner costs a calibration far more than a missing one.
  std::map<int, std::array<bool, 4>> dropped;
  for (auto& [id, t] : tags) dropped[id] = {false, false, false, false};
  if (options_.refine) {
    for (auto& [id, t] : tags) {
      std::vector<cv::Point2d> nb, np;
      neighbour_corners(id, &nb, &np);
      const double limit = std::max(0.35, 0.07 * tag_pixels(t) * cell / s);
      for (int k = 0; k < 4; ++k) {
        const cv::Point2d bc = board_corner(id, k);
        const auto predicted = PredictLocally(nb, np, Eigen::Vector2d(bc.x, bc.y), p);
        if (!predicted || (*predicted - t.corners[k]).norm() <= limit) continue;
        Tag moved = t;
        moved.corners[k] = *predicted;
        Eigen::Vector2d again;
        const auto hm = tag_homography(moved);
        if (hm && refine_corner(moved, *hm, k, &again, std::nullopt, nullptr) && (again - *predicted).norm() <= limit) {
          t.corners[k] = again;
          refined[id][k] = true;
        } else {
          dropped[id][k] = true;
          ++result.corners_dropped;
        }
      }
    }
  }
  for (auto& [id, t] : tags) {
    result.tag_ids.push_back(id);
    for (int k = 0; k < 4; ++k) {
      if (dropped[id][k]) continue;
      DetectedCorner dc;
      const target::BoardCorner bc = board_.Corner(id, k);
      dc.tag_id = id;
      dc.corner = k;
      dc.board_x = bc.x;
      dc.board_y = bc.y;
      dc.pixel_x = t.corners[k].x();
      dc.pixel_y = t.corners[k].y();
      dc.refined = refined[id][k];
      result.corners.push_back(dc);
    }
  }
  result.tags_detected = static_cast<int>(result.tag_ids.size());
  result.tags_rejected = static_cast<int>(result.rejections.size());
  return result;
}

std::optional<double> SampleFlat(const cv::Mat& flat, double pixel_x, double pixel_y, int* excluded) {
  const int cx = static_cast<int>(std::lround(pixel_x)), cy = static_cast<int>(std::lround(pixel_y));
  const double full = flat.depth() == CV_16U ? 65535.0 : 255.0;
  std::vector<double> values;
  int total = 0, clipped = 0;
  for (int y = cy - 2; y <= cy + 2; ++y) {
    for (int x = cx - 2; x <= cx + 2; ++x) {
      if (x < 0 || y < 0 || x >= flat.cols || y >= flat.rows) continue;
      ++total;
      const double v = flat.depth() == CV_16U ? flat.at<uint16_t>(y, x) : flat.at<uchar>(y, x);
      if (v <= 0 || v >= full) {
        ++clipped;
        continue;
      }
      values.push_back(v);
    }
  }
  if (excluded) *excluded += clipped;
  if (total == 0 || 2 * static_cast<int>(values.size()) <= total) return std::nullopt;
  std::nth_element(values.begin(), values.begin() + values.size() / 2, values.end());
  double median = values[values.size() / 2];
  if (values.size() % 2 == 0) {
    median = 0.5 * (median + *std::max_element(values.begin(), values.begin() + values.size() / 2));
  }
  return median;
}

}  // namespace orthocal::detect
