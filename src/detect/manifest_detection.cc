#include "orthocal/detect/manifest_detection.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>
#include <map>
#include <mutex>
#include <optional>
#include <set>

#include <nlohmann/json.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>

#include "orthocal/core/error.h"
#include "orthocal/core/robust_statistics.h"
#include "orthocal/detect/charuco_detector.h"
#include "orthocal/detect/chessboard_detector.h"
#include "orthocal/io/image_io.h"

namespace orthocal::detect {
namespace {

// A white-gap sample is kept only where the gap is at least this wide in the image (px): the
// 5 × 5 window and the blur of the black edges on either side stay apart.
constexpr double kMinGapPixels = 8.0;
// ... and where no pixel of its window is below this fraction of the window's median: a window
// that reaches ink or the board's edge, or a gap the homography misplaced.
constexpr double kMinWindowFraction = 0.75;
// ... and where it is at least this fraction of the capture's median white sample (the ink is
// a twentieth of the white, vignetting over one board rarely below a third) and this fraction of
// the median of its nearest samples in the capture.
constexpr double kMinWhiteFraction = 0.3;
constexpr double kMinLocalFraction = 0.8;
constexpr size_t kLocalSamples = 8;

// The smallest value of the 5 × 5 window at a pixel (what SampleWindowMedian's median is of).
double WindowMin(const cv::Mat& image, double pixel_x, double pixel_y) {
  const int cx = static_cast<int>(std::lround(pixel_x)),
            cy = static_cast<int>(std::lround(pixel_y));
  double least = std::numeric_limits<double>::infinity();
  for (int y = std::max(0, cy - 2); y <= std::min(image.rows - 1, cy + 2); ++y) {
    for (int x = std::max(0, cx - 2); x <= std::min(image.cols - 1, cx + 2); ++x)
      least = std::min(least, image.depth() == CV_16U ? double(image.at<uint16_t>(y, x))
                                                      : double(image.at<uchar>(y, x)));
  }
  return least;
}

// White gaps, sampled in the capture through the nearest found tag's homography, where the gap
// is wide enough in the image and its window uniform (the constants above).
std::vector<WhiteSample> SampleWhiteGaps(const cv::Mat& image, const target::BoardGeometry& board,
                                         const ImageDetection& d, int* excluded) {
  std::map<int, cv::Matx33d> homographies;
  for (size_t i = 0; i + 3 < d.corners.size(); i += 4) {
    std::vector<cv::Point2d> b, p;
    for (size_t k = i; k < i + 4; ++k) {
      b.emplace_back(d.corners[k].board_x, d.corners[k].board_y);
      p.emplace_back(d.corners[k].pixel_x, d.corners[k].pixel_y);
    }
    const cv::Mat h = cv::findHomography(b, p, 0);
    if (!h.empty()) homographies[d.corners[i].tag_id] = cv::Matx33d(h);
  }
  std::vector<WhiteSample> out;
  if (homographies.empty()) return out;
  const target::TargetSpec& spec = board.spec();
  for (const Eigen::Vector2d& w : board.white_points()) {
    // The nearest tag by its centre.
    int best = -1;
    double best_d = 1e300;
    for (const auto& [id, h] : homographies) {
      const int row = (id - spec.first_id) / spec.cols, col = (id - spec.first_id) % spec.cols;
      const double cx = col * spec.pitch() + 0.5 * spec.tag_size,
                   cy = row * spec.pitch() + 0.5 * spec.tag_size;
      const double dist = std::hypot(w.x() - cx, w.y() - cy);
      if (dist < best_d) {
        best_d = dist;
        best = id;
      }
    }
    if (best_d > 1.5 * spec.pitch()) continue;
    const cv::Matx33d& h = homographies.at(best);
    const auto project = [&](double bx, double by) {
      const double s = h(2, 0) * bx + h(2, 1) * by + h(2, 2);
      return Eigen::Vector2d((h(0, 0) * bx + h(0, 1) * by + h(0, 2)) / s,
                             (h(1, 0) * bx + h(1, 1) * by + h(1, 2)) / s);
    };
    const Eigen::Vector2d p = project(w.x(), w.y());
    const double half = 0.5 * spec.gap();
    const double width =
        std::min((project(w.x() + half, w.y()) - project(w.x() - half, w.y())).norm(),
                 (project(w.x(), w.y() + half) - project(w.x(), w.y() - half)).norm());
    if (!(width >= kMinGapPixels)) continue;
    const auto v = SampleWindowMedian(image, p.x(), p.y(), excluded);
    if (v && WindowMin(image, p.x(), p.y()) >= kMinWindowFraction * *v)
      out.push_back({w.x(), w.y(), p.x(), p.y(), *v});
  }
  // A window wholly on ink passes the test above (a tag whose corners are wrong misplaces its
  // gaps). Vignetting changes slowly: a sample below kMinLocalFraction of the median of its
  // kLocalSamples nearest, or below kMinWhiteFraction of the capture's median, is not white.
  std::vector<double> values;
  for (const WhiteSample& s : out) values.push_back(s.intensity);
  if (values.empty()) return out;
  const double median = Median(values);
  std::vector<WhiteSample> kept;
  for (const WhiteSample& s : out) {
    std::vector<std::pair<double, double>> near;  // squared distance, intensity
    for (const WhiteSample& o : out) {
      if (&o != &s)
        near.push_back(
            {std::pow(o.pixel_x - s.pixel_x, 2) + std::pow(o.pixel_y - s.pixel_y, 2), o.intensity});
    }
    const size_t k = std::min(near.size(), kLocalSamples);
    std::partial_sort(near.begin(), near.begin() + static_cast<std::ptrdiff_t>(k), near.end());
    std::vector<double> local;
    for (size_t i = 0; i < k; ++i) local.push_back(near[i].second);
    const bool white = s.intensity >= kMinWhiteFraction * median &&
                       (local.empty() || s.intensity >= kMinLocalFraction * Median(local));
    if (white) kept.push_back(s);
  }
  return kept;
  return out;
}

// Throws unless a flat or dark frame has the capture's size and bit depth.
void CheckSameFormat(const cv::Mat& other, const std::string& other_path, const char* what,
                     const cv::Mat& image, const std::string& image_path) {
  auto format = [](const cv::Mat& m) {
    return std::to_string(m.cols) + "x" + std::to_string(m.rows) + " " +
           (m.depth() == CV_16U ? "16" : "8") + "-bit";
  };
  if (other.size() != image.size() || other.depth() != image.depth()) {
    throw InputError(other_path + ": the " + what + " is " + format(other) + " but " + image_path +
                     " is " + format(image) +
                     "; flats and dark frames must come from the same camera in the same format");
  }
}

}  // namespace

namespace {

// One camera, one format: every capture of the size and bit depth of its camera's first.
void CheckOneFormatPerCamera(const std::string& path, const ManifestDetection& out) {
  std::map<std::string, const CaptureDetection*> first;
  for (const CaptureDetection& c : out.captures) {
    const CaptureDetection& f = *first.emplace(c.camera, &c).first->second;
    if (c.width != f.width || c.height != f.height || c.bit_depth != f.bit_depth) {
      throw InputError(path + ": " + c.image + " is " + std::to_string(c.width) + "x" +
                       std::to_string(c.height) + " " + std::to_string(c.bit_depth) + "-bit but " +
                       f.image + " is " + std::to_string(f.width) + "x" + std::to_string(f.height) +
                       " " + std::to_string(f.bit_depth) +
                       "-bit; every capture must come from one camera in one format");
    }
  }
}

}  // namespace

ManifestDetection WithoutPoses(const ManifestDetection& d, const std::set<std::string>& poses) {
  ManifestDetection out = d;
  out.captures.clear();
  for (const CaptureDetection& c : d.captures) {
    if (!poses.count(c.pose)) out.captures.push_back(c);
  }
  std::set<std::string> left;
  for (const CaptureDetection& c : out.captures) left.insert(c.pose);
  out.multi_pose = left.size() > 1;
  return out;
}

ImageDetection DetectTarget(const cv::Mat& image, const target::TargetSpec& target,
                            const DetectorOptions& options) {
  if (target.is_charuco()) return DetectCharuco(image, target);
  if (target.is_chessboard()) return DetectChessboard(image, target);
  return BoardDetector(target::BoardGeometry(target), options).Detect(image);
}

bool IsRig(const ManifestDetection& detections) {
  return std::any_of(detections.captures.begin(), detections.captures.end(),
                     [](const CaptureDetection& c) { return !c.camera.empty(); });
}

std::vector<std::pair<std::string, ManifestDetection>> SplitByCamera(const ManifestDetection& d) {
  std::vector<std::pair<std::string, ManifestDetection>> out;
  for (const CaptureDetection& c : d.captures) {
    auto it =
        std::find_if(out.begin(), out.end(), [&](const auto& e) { return e.first == c.camera; });
    if (it == out.end()) {
      ManifestDetection one;
      one.manifest = d.manifest + (c.camera.empty() ? "" : " (camera " + c.camera + ")");
      one.target = d.target;
      out.emplace_back(c.camera, std::move(one));
      it = out.end() - 1;
    }
    it->second.captures.push_back(c);
  }
  for (auto& [id, one] : out) {
    std::vector<std::string> poses;
    for (const CaptureDetection& c : one.captures) {
      if (std::find(poses.begin(), poses.end(), c.pose) == poses.end()) poses.push_back(c.pose);
    }
    one.multi_pose = poses.size() > 1;
  }
  return out;
}

ManifestDetection DetectManifest(const CaptureManifest& manifest, const DetectorOptions& options,
                                 const std::function<void(int, int)>& progress) {
  // Aprilgrids through the board detector; chessboards and ChArUco boards through their own
  // (no white gaps to sample).
  const bool chessboard = manifest.target.is_checkered();
  std::optional<target::BoardGeometry> board;
  std::optional<BoardDetector> detector;
  if (!chessboard) {
    board.emplace(manifest.target);
    detector.emplace(*board, options);
  }
  ManifestDetection out;
  out.manifest = manifest.path;
  out.target = manifest.target;
  out.multi_pose = manifest.multi_pose;
  out.captures.resize(manifest.captures.size());
  // Flats are read once each, on demand.
  std::mutex flat_mutex;
  std::map<std::string, cv::Mat> flats;
  auto flat_at = [&](double level, const ManifestImage& capture) -> cv::Mat {
    const ManifestImage* f = manifest.FlatAt(level, capture.pose, capture.camera);
    if (!f) return cv::Mat();
    std::lock_guard<std::mutex> lock(flat_mutex);
    auto it = flats.find(f->path);
    if (it == flats.end()) it = flats.emplace(f->path, io::ReadGrayImage(f->path)).first;
    return it->second;
  };
  std::atomic<int> done{0};
  std::mutex error_mutex, progress_mutex;
  std::string first_error;
  cv::parallel_for_(
      cv::Range(0, static_cast<int>(manifest.captures.size())), [&](const cv::Range& range) {
        for (int i = range.start; i < range.end; ++i) {
          try {
            const ManifestImage& m = manifest.captures[i];
            CaptureDetection& c = out.captures[i];
            const cv::Mat image = io::ReadGrayImage(m.path);
            if (image.cols < kMinCaptureSide || image.rows < kMinCaptureSide) {
              throw InputError(m.path + ": the image is " + std::to_string(image.cols) + "x" +
                               std::to_string(image.rows) +
                               ", too small to show a target; captures need at least " +
                               std::to_string(kMinCaptureSide) + " px a side");
            }
            c.image = m.name;
            c.level = m.level;
            c.pose = m.pose;
            c.camera = m.camera;
            c.width = image.cols;
            c.height = image.rows;
            c.bit_depth = image.depth() == CV_16U ? 16 : 8;
            c.detection = manifest.target.is_charuco() ? DetectCharuco(image, manifest.target)
                          : manifest.target.is_chessboard()
                              ? DetectChessboard(image, manifest.target)
                              : detector->Detect(image);
            for (int id = manifest.target.first_id;
                 id < manifest.target.first_id + manifest.target.tag_count(); ++id) {
              if (!std::binary_search(c.detection.tag_ids.begin(), c.detection.tag_ids.end(), id))
                c.missing_tags.push_back(id);
            }
            const cv::Mat flat = flat_at(m.level, m);
            if (!flat.empty()) {
              const ManifestImage* f = manifest.FlatAt(m.level, m.pose, m.camera);
              CheckSameFormat(flat, f->path, "flat", image, m.path);
              c.intensity_source = "flat";
              c.flat = f->name;
              for (DetectedCorner& corner : c.detection.corners) {
                corner.intensity =
                    SampleFlat(flat, corner.pixel_x, corner.pixel_y, &c.intensity_excluded);
              }
              // The dark frame at the same pixels: the level-0 plane of the intensity lattice.
              const cv::Mat dark = m.level > 0 ? flat_at(0.0, m) : cv::Mat();
              if (!dark.empty()) {
                CheckSameFormat(dark, manifest.FlatAt(0.0, m.pose, m.camera)->path, "dark frame",
                                image, m.path);
                int ignored = 0;
                for (DetectedCorner& corner : c.detection.corners) {
                  corner.dark_intensity =
                      SampleFlat(dark, corner.pixel_x, corner.pixel_y, &ignored);
                }
              }
            } else if (chessboard) {
              c.intensity_source = "none";
            } else {
              c.intensity_source = "white_gaps";
              c.white_samples = SampleWhiteGaps(image, *board, c.detection, &c.intensity_excluded);
            }
            if (!chessboard) {
              int ignored = 0;
              const std::vector<WhiteSample> own =
                  c.intensity_source == "white_gaps"
                      ? c.white_samples
                      : SampleWhiteGaps(image, *board, c.detection, &ignored);
              std::vector<double> v;
              for (const WhiteSample& w : own) v.push_back(w.intensity);
              if (!v.empty()) c.white_level = UpperMedian(v);
            }
          } catch (const std::exception& e) {
            std::lock_guard<std::mutex> lock(error_mutex);
            if (first_error.empty()) first_error = e.what();
          }
          const int n = ++done;
          if (progress) {
            std::lock_guard<std::mutex> lock(progress_mutex);
            progress(n, static_cast<int>(manifest.captures.size()));
          }
        }
      });
  if (!first_error.empty()) throw InputError(first_error);
  CheckOneFormatPerCamera(manifest.path, out);
  return out;
}

std::string ToJson(const ManifestDetection& d) {
  using Json = nlohmann::ordered_json;
  Json images = Json::array();
  for (const CaptureDetection& c : d.captures) {
    Json corners = Json::array();
    for (const DetectedCorner& k : c.detection.corners) {
      Json j = {{"tag_id", k.tag_id},
                {"corner", k.corner},
                {"board_x", k.board_x},
                {"board_y", k.board_y}};
      if (k.board_z != 0) j["board_z"] = k.board_z;
      j["pixel_x"] = k.pixel_x;
      j["pixel_y"] = k.pixel_y;
      if (k.intensity) j["intensity"] = *k.intensity;
      j["refined"] = k.refined;
      corners.push_back(j);
    }
    Json rejections = Json::array();
    for (const TagRejection& r : c.detection.rejections)
      rejections.push_back({{"tag_id", r.tag_id}, {"reason", r.reason}});
    Json image = {{"image", c.image}};
    if (!c.pose.empty()) image["pose"] = c.pose;
    if (!c.camera.empty()) image["camera"] = c.camera;
    image.update(Json{{"level", c.level},
                      {"width", c.width},
                      {"height", c.height},
                      {"bit_depth", c.bit_depth},
                      {"tags_detected", c.detection.tags_detected},
                      {"tags_recovered", c.detection.tags_recovered},
                      {"tags_rejected", c.detection.tags_rejected},
                      {"corners_refined", c.detection.corners_refined},
                      {"corners_repaired", c.detection.corners_repaired},
                      {"corners_dropped", c.detection.corners_dropped},
                      {"missing_tags", c.missing_tags},
                      {"rejections", rejections},
                      {"intensity_source", c.intensity_source},
                      {"intensity_excluded_pixels", c.intensity_excluded},
                      {"corners", corners}});
    if (!c.detection.pose_warning.empty()) image["pose_warning"] = c.detection.pose_warning;
    if (c.white_level) image["white_level"] = *c.white_level;
    if (!c.flat.empty()) image["flat"] = c.flat;
    if (!c.white_samples.empty()) {
      Json white = Json::array();
      for (const WhiteSample& w : c.white_samples) {
        white.push_back({{"board_x", w.board_x},
                         {"board_y", w.board_y},
                         {"pixel_x", w.pixel_x},
                         {"pixel_y", w.pixel_y},
                         {"intensity", w.intensity}});
      }
      image["white_samples"] = white;
    }
    images.push_back(image);
  }
  Json j = {{"format", "orthocal-detections"},
            {"version", 1},
            {"pixel_convention", "OpenCV: (0,0) is the centre of the top-left pixel"},
            {"intensity_unit", "DN of the image: 0..255 (8-bit) or 0..65535 (16-bit)"},
            {"manifest", d.manifest},
            {"target", Json::parse(target::ToJson(d.target))},
            {"poses", d.multi_pose ? "multi" : "single"},
            {"images", images}};
  return j.dump(1) + "\n";
}

}  // namespace orthocal::detect
