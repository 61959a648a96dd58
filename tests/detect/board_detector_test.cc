#include "orthocal/detect/board_detector.h"

#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <random>
#include <set>
#include <sstream>

#include <Eigen/SVD>
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "orthocal/io/image_io.h"
#include "orthocal/sim/scene.h"
#include "orthocal/sim/simulate.h"
#include "test_support.h"

namespace orthocal::detect {
namespace {

namespace fs = std::filesystem;

// A scene no test tunes against: strong barrel distortion, 8-bit, read noise 1.5 DN, blur 0.7.
sim::Scene NoisyScene(int border_bits, std::uint64_t seed, double gamma = 2.2) {
  const std::string grid = border_bits == 2 ? R"("border_bits": 2, "corner_squares": true)"
                                            : R"("border_bits": 1, "corner_squares": false)";
  return sim::ParseScene(R"({
    "target": {"type": "aprilgrid", "rows": 6, "cols": 6, "tag_size": 0.05, "tag_spacing": 0.3, )" +
                             grid + R"(},
    "camera": {"width": 900, "height": 700, "fx": 520, "fy": 521, "cx": 452.3, "cy": 347.8,
               "model": "brown_conrady", "k1": -0.34, "k2": 0.11, "p1": 0.0006, "p2": -0.0004},
    "pose": {"distance": 0.48, "rotation_deg": [14, -18, 7]},
    "levels": [1.0],
    "vignetting": {"v2": -0.3},
    "response": {"model": "gamma", "gamma": )" +
                             std::to_string(gamma) + R"(, "gain": 225, "dark": 7},
    "noise": {"read": 1.5, "electrons_per_dn": 6, "seed": )" +
                             std::to_string(seed) + R"(},
    "blur_sigma": 0.7, "supersample": 8})",
                         "scene", ".");
}

struct Accuracy {
  int found = 0, total = 0;
  double rms = 0, max = 0, bias_x = 0, bias_y = 0;
  int dropped = 0;
};

Accuracy Measure(const sim::Scene& scene) {
  const sim::CameraTruth truth(scene);
  const target::BoardGeometry board(scene.target);
  const cv::Mat image =
      sim::ExposeImage(truth, sim::RenderReflectance(truth, board, 1.0, false), 1.0, scene.seed);
  const BoardDetector detector(board);
  const ImageDetection d = detector.Detect(image);
  Accuracy a;
  a.found = d.tags_detected;
  a.dropped = d.corners_dropped;
  a.total = scene.target.tag_count();
  double sum2 = 0;
  for (const DetectedCorner& c : d.corners) {
    const auto z = truth.PixelOfBoard(Eigen::Vector2d(c.board_x, c.board_y), 1.0);
    const double dx = c.pixel_x - z->x(), dy = c.pixel_y - z->y();
    sum2 += dx * dx + dy * dy;
    a.max = std::max(a.max, std::hypot(dx, dy));
    a.bias_x += dx / d.corners.size();
    a.bias_y += dy / d.corners.size();
  }
  a.rms = std::sqrt(sum2 / d.corners.size());
  return a;
}

class SimulatedGrid : public ::testing::TestWithParam<int> {};

TEST_P(SimulatedGrid, CornersAreAccurateAndUnbiased) {
  double worst_rms = 0, worst_bias = 0;
  for (std::uint64_t seed : {101, 202}) {
    const Accuracy a = Measure(NoisyScene(GetParam(), seed));
    std::printf("border %d seed %llu: %d/%d tags, corner rms %.4f px, bias (%.4f, %.4f) px\n",
                GetParam(), static_cast<unsigned long long>(seed), a.found, a.total, a.rms,
                a.bias_x, a.bias_y);
    EXPECT_EQ(a.found, a.total);
    EXPECT_LE(a.max, GetParam() == 1 ? 0.3 : 0.1);
    EXPECT_EQ(a.dropped, 0);
    worst_rms = std::max(worst_rms, a.rms);
    worst_bias = std::max(worst_bias, std::hypot(a.bias_x, a.bias_y));
  }
  // The targets (issues 4 and 13) are 0.03 px RMS and 0.01 px bias. Measured (this scene, seeds
  // 101 and 202), with the probit edge fit and the neighbourhood's curvature: 2-bit 0.023–0.024
  // RMS, bias ≤ 0.007, which meets them; 1-bit 0.046–0.047, bias ≤ 0.011, which does not yet
  // (it was 0.078–0.079 and 0.017). The 1-bit bounds hold the gains.
  EXPECT_LE(worst_rms, GetParam() == 1 ? 0.055 : 0.03);
  EXPECT_LE(worst_bias, GetParam() == 1 ? 0.015 : 0.01);
}

// With a linear response, the refinement used to lock some corners of the Kalibr grid onto a
// corner square's edge, up to 22 px away (seed 101). The check against the neighbours' grid
// refines them again; none may be far off, and none need be dropped here. (Gamma 2.2: above.)
TEST_P(SimulatedGrid, NoCornerIsFarOffWithALinearResponse) {
  const Accuracy a = Measure(NoisyScene(GetParam(), 101, 1.0));
  std::printf("border %d gamma 1: rms %.4f px, max %.4f px, bias (%.4f, %.4f) px, %d dropped\n",
              GetParam(), a.rms, a.max, a.bias_x, a.bias_y, a.dropped);
  EXPECT_EQ(a.found, a.total);
  EXPECT_LE(a.max, GetParam() == 1 ? 0.3 : 0.1);
  EXPECT_EQ(a.dropped, 0);
  // Measured: 1-bit 0.030 px, 2-bit 0.016 px.
  EXPECT_LE(a.rms, GetParam() == 1 ? 0.035 : 0.03);
}

INSTANTIATE_TEST_SUITE_P(BorderBits, SimulatedGrid, ::testing::Values(1, 2));

const char* RealData() { return std::getenv("ORTHOCAL_REALDATA"); }

target::TargetSpec KalibrGrid(int rows, int cols) {
  target::TargetSpec s;
  s.rows = rows;
  s.cols = cols;
  return s;
}

// Where a cubic in board coordinates, fitted to the corners of the tags around `id` (not its
// own), puts each of its corners; nullopt with fewer than four neighbours found. Written here,
// independently of the detector's own neighbourhood map.
std::optional<std::array<Eigen::Vector2d, 4>> FromNeighbours(const target::BoardGeometry& board,
                                                             const ImageDetection& d, int id) {
  const target::TargetSpec& spec = board.spec();
  const int row = (id - spec.first_id) / spec.cols, col = (id - spec.first_id) % spec.cols;
  std::vector<Eigen::Vector2d> b, z;
  for (const DetectedCorner& c : d.corners) {
    const int r = (c.tag_id - spec.first_id) / spec.cols,
              q = (c.tag_id - spec.first_id) % spec.cols;
    if (c.tag_id == id || std::abs(r - row) > 1 || std::abs(q - col) > 1) continue;
    b.emplace_back(c.board_x, c.board_y);
    z.emplace_back(c.pixel_x, c.pixel_y);
  }
  if (b.size() < 16) return std::nullopt;
  const target::BoardCorner c0 = board.Corner(id, 0);
  const double scale = spec.pitch();
  auto basis = [&](const Eigen::Vector2d& p) {
    const double x = (p.x() - c0.x) / scale, y = (p.y() - c0.y) / scale;
    Eigen::Matrix<double, 1, 10> row;
    row << 1, x, y, x * x, x * y, y * y, x * x * x, x * x * y, x * y * y, y * y * y;
    return row;
  };
  Eigen::MatrixXd a(b.size(), 10), rhs(b.size(), 2);
  for (size_t i = 0; i < b.size(); ++i) {
    a.row(i) = basis(b[i]);
    rhs.row(i) = z[i].transpose();
  }
  const Eigen::MatrixXd coef = a.jacobiSvd(Eigen::ComputeThinU | Eigen::ComputeThinV).solve(rhs);
  std::array<Eigen::Vector2d, 4> out;
  for (int k = 0; k < 4; ++k) {
    const target::BoardCorner c = board.Corner(id, k);
    out[k] = (basis(Eigen::Vector2d(c.x, c.y)) * coef).transpose();
  }
  return out;
}

TEST(RealImages, FindsEveryTagTheirOwnDetectorFinds) {
  if (!RealData()) GTEST_SKIP() << "ORTHOCAL_REALDATA is not set; skipping the real-image counts";
  const std::map<std::string, std::pair<target::TargetSpec, int>> expected = {
      // The peer detector's counts: 36 on every 6 x 6 frame and 66 on iphone.png (top.png: 22
      // before issue 13's thinned search pass and smooth-map recovery, 33 before issue 27's
      // shifted read of the 5 x 5 map; libapriltag alone finds 19 at its best).
      {"EuRoC.png", {KalibrGrid(6, 6), 36}},
      {"TUM_VI.png", {KalibrGrid(6, 6), 36}},
      {"right.png", {KalibrGrid(6, 6), 36}},
      {"top.png", {KalibrGrid(6, 6), 36}},
      {"iphone.png", {KalibrGrid(6, 11), 66}}};
  for (const auto& [name, e] : expected) {
    const std::string path = std::string(RealData()) + "/aprilgrid-rs/" + name;
    if (!fs::exists(path)) GTEST_SKIP() << path << " is missing";
    const target::BoardGeometry board(e.first);
    const BoardDetector detector(board);
    const ImageDetection d = detector.Detect(io::ReadGrayImage(path));
    // Every corner against an independent fit of its neighbours' corners: a wrong id, or a
    // corner on the wrong structure, is a pitch or a cell away.
    double worst = 0;
    int checked = 0;
    std::map<int, std::array<const DetectedCorner*, 4>> by_tag;
    for (const DetectedCorner& c : d.corners) by_tag[c.tag_id][c.corner] = &c;
    for (const auto& [id, corners] : by_tag) {
      const auto predicted = FromNeighbours(board, d, id);
      if (!predicted) continue;
      for (int k = 0; k < 4; ++k) {
        if (!corners[k]) continue;
        worst = std::max(
            worst,
            ((*predicted)[k] - Eigen::Vector2d(corners[k]->pixel_x, corners[k]->pixel_y)).norm());
        ++checked;
      }
    }
    std::printf(
        "%s: %d tags (%d recovered), %d rejected, %d corners (%d refined, %d repaired, %d "
        "dropped); "
        "%d checked against their neighbours, worst %.3f px\n",
        name.c_str(), d.tags_detected, d.tags_recovered, d.tags_rejected,
        static_cast<int>(d.corners.size()), d.corners_refined, d.corners_repaired,
        d.corners_dropped, checked, worst);
    EXPECT_EQ(d.tags_detected, e.second) << name;
    EXPECT_LE(worst, 1.0) << name;
    EXPECT_GE(checked, static_cast<int>(d.corners.size()) / 2) << name;
    for (const DetectedCorner& c : d.corners) ASSERT_TRUE(board.HasTag(c.tag_id));
  }
}

// The real frames turned in the image plane (resampled about their centre, the corners that
// leave the frame cut off): every tag the upright frame gives whose corners stay in view must
// still be found, with the same ids.
TEST(RealImages, FindsTheSameTagsInTheFramesTurned) {
  if (!RealData()) GTEST_SKIP() << "ORTHOCAL_REALDATA is not set; skipping the turned real frames";
  for (const std::string name : {"EuRoC.png", "TUM_VI.png", "right.png"}) {
    const std::string path = std::string(RealData()) + "/aprilgrid-rs/" + name;
    if (!fs::exists(path)) GTEST_SKIP() << path << " is missing";
    const target::BoardGeometry board(KalibrGrid(6, 6));
    const BoardDetector detector(board);
    const cv::Mat upright = io::ReadGrayImage(path);
    const ImageDetection reference = detector.Detect(upright);
    for (double angle : {45.0, 90.0, 135.0, 200.0}) {
      const cv::Point2f centre((upright.cols - 1) / 2.0f, (upright.rows - 1) / 2.0f);
      const cv::Mat rotation = cv::getRotationMatrix2D(centre, angle, 1.0);
      cv::Mat turned;
      cv::warpAffine(upright, turned, rotation, upright.size(), cv::INTER_CUBIC,
                     cv::BORDER_REPLICATE);
      const ImageDetection d = detector.Detect(turned);
      const cv::Matx23d m(rotation);
      int expected = 0, found = 0;
      double worst = 0;
      std::map<std::pair<int, int>, Eigen::Vector2d> ours;
      for (const DetectedCorner& c : d.corners)
        ours[{c.tag_id, c.corner}] = Eigen::Vector2d(c.pixel_x, c.pixel_y);
      std::map<int, int> in_view;
      for (const DetectedCorner& c : reference.corners) {
        const Eigen::Vector2d q(m(0, 0) * c.pixel_x + m(0, 1) * c.pixel_y + m(0, 2),
                                m(1, 0) * c.pixel_x + m(1, 1) * c.pixel_y + m(1, 2));
        // 30 px inside: the replicated border must not touch the tag or its quiet zone.
        if (q.x() > 30 && q.y() > 30 && q.x() < turned.cols - 31 && q.y() < turned.rows - 31)
          ++in_view[c.tag_id];
        const auto it = ours.find({c.tag_id, c.corner});
        if (it != ours.end()) worst = std::max(worst, (it->second - q).norm());
      }
      const std::set<int> ids(d.tag_ids.begin(), d.tag_ids.end());
      for (const auto& [id, n] : in_view) {
        if (n < 4) continue;
        ++expected;
        found += ids.count(id);
      }
      std::printf(
          "%s turned %.0f deg: %d tags (%d of the %d upright ones in view), worst corner %.3f px "
          "from the "
          "upright detection turned\n",
          name.c_str(), angle, d.tags_detected, found, expected, worst);
      if (name == std::string("right.png") && angle != 90.0) {
        // Not met yet: turned off the pixel grid, right.png's tags in the fisheye's corner are
        // lost (measured 35, 30 and 30 of the upright frame's 36, 36 and 31 at 45°, 135° and
        // 200°; 29, 28 and 26 before issue 27's shifted read, 24, 21 and 12 before the thinned
        // search pass). The floor keeps what works.
        EXPECT_GE(found, expected - 6) << name << " turned " << angle;
      } else {
        EXPECT_EQ(found, expected) << name << " turned " << angle;
      }
      for (int id : d.tag_ids) EXPECT_TRUE(board.HasTag(id));
      // Resampling by cubic interpolation moves the corners a little.
      EXPECT_LT(worst, 0.5) << name << " turned " << angle;
    }
  }
}

std::vector<std::string> SplitCsv(const std::string& line) {
  std::vector<std::string> f;
  std::stringstream ss(line);
  std::string cell;
  while (std::getline(ss, cell, ',')) f.push_back(cell);
  return f;
}

TEST(RealImages, AgreesWithYacOnItsMocapImages) {
  if (!RealData()) GTEST_SKIP() << "ORTHOCAL_REALDATA is not set; skipping the yac comparison";
  const fs::path root = fs::path(RealData()) / "yac/mocap";
  if (!fs::exists(root)) GTEST_SKIP() << root << " is missing";
  const target::BoardGeometry board(KalibrGrid(6, 6));
  const BoardDetector detector(board);
  std::vector<double> distances;
  int images = 0, theirs = 0;
  for (const auto& entry : fs::directory_iterator(root / "corners/data")) {
    const fs::path image = root / "images/data" / (entry.path().stem().string() + ".jpg");
    if (!fs::exists(image)) continue;
    const ImageDetection d = detector.Detect(io::ReadGrayImage(image.string()));
    std::map<std::pair<int, int>, const DetectedCorner*> ours;
    for (const DetectedCorner& c : d.corners) ours[{c.tag_id, c.corner}] = &c;
    std::ifstream in(entry.path());
    std::string line;
    while (std::getline(in, line)) {
      if (line.empty() || line[0] == '#') continue;
      const auto f = SplitCsv(line);
      ++theirs;
      const auto it = ours.find({std::stoi(f[10]), std::stoi(f[11])});
      if (it == ours.end()) continue;
      // Board coordinates identical; yac's pixels are libapriltag's minus half a pixel, i.e.
      // OpenCV's.
      EXPECT_NEAR(it->second->board_x, std::stod(f[7]), 1e-6);
      EXPECT_NEAR(it->second->board_y, std::stod(f[8]), 1e-6);
      distances.push_back(
          std::hypot(it->second->pixel_x - std::stod(f[5]), it->second->pixel_y - std::stod(f[6])));
    }
    ++images;
  }
  ASSERT_GT(distances.size(), 500u);
  std::sort(distances.begin(), distances.end());
  const double median = distances[distances.size() / 2];
  std::printf(
      "yac mocap: %d images, %zu of yac's %d corners matched, median distance %.3f px, 99th "
      "percentile "
      "%.3f px, max %.3f px\n",
      images, distances.size(), theirs, median, distances[distances.size() * 99 / 100],
      distances.back());
  // Targets (issue 13): median ≤ 0.15 px (measured 0.145) with ≥ 97 % of yac's corners matched
  // (3947 of 4008, 98.5 %; 3842 before the neighbour check's tolerance followed the fit's own
  // residual).
  EXPECT_LE(median, 0.15);
  EXPECT_GE(distances.size() * 100, static_cast<size_t>(theirs) * 97);
}

TEST(RealImages, MatchesAprilRoboticsExpectedOutput) {
  if (!RealData()) GTEST_SKIP() << "ORTHOCAL_REALDATA is not set; skipping the apriltag photos";
  const fs::path dir = fs::path(RealData()) / "apriltag";
  if (!fs::exists(dir)) GTEST_SKIP() << dir << " is missing";
  target::TargetSpec spec;  // stock tag36h11 with a 1-bit border; the board itself is irrelevant
  spec.border_bits = 1;
  spec.corner_squares = false;
  spec.rows = spec.cols = 1;
  const BoardDetector detector{target::BoardGeometry(spec)};
  int photos = 0, coordinates = 0, within = 0;
  double worst = 0;
  for (const auto& entry : fs::directory_iterator(dir)) {
    if (entry.path().extension() != ".jpg") continue;
    // The luma plane as the JPEG stores it, as apriltag's own decoder takes it.
    cv::Mat gray = cv::imread(entry.path().string(), cv::IMREAD_GRAYSCALE);
    // apriltag's own test: quad_decimate 1, refine_edges off, the rest at their defaults.
    std::vector<RawTag> found = detector.DetectRaw(gray, 1.0, false);
    std::vector<std::array<double, 9>> ours, theirs;
    for (const RawTag& t : found) {
      ours.push_back({double(t.id), t.corners[0][0], t.corners[0][1], t.corners[1][0],
                      t.corners[1][1], t.corners[2][0], t.corners[2][1], t.corners[3][0],
                      t.corners[3][1]});
    }
    std::ifstream in(fs::path(entry.path()).replace_extension(".txt"));
    std::string line;
    while (std::getline(in, line)) {
      std::array<double, 9> v{};
      if (std::sscanf(line.c_str(), "%lf, (%lf %lf), (%lf %lf), (%lf %lf), (%lf %lf)", &v[0], &v[1],
                      &v[2], &v[3], &v[4], &v[5], &v[6], &v[7], &v[8]) == 9) {
        theirs.push_back(v);
      }
    }
    std::sort(ours.begin(), ours.end());
    std::sort(theirs.begin(), theirs.end());
    ASSERT_EQ(ours.size(), theirs.size()) << entry.path();
    for (size_t i = 0; i < ours.size(); ++i) {
      for (int k = 1; k < 9; ++k) {
        const double diff = std::abs(ours[i][k] - theirs[i][k]);
        worst = std::max(worst, diff);
        ++coordinates;
        within += diff <= 0.1;
      }
      EXPECT_EQ(ours[i][0], theirs[i][0]);
    }
    ++photos;
  }
  std::printf(
      "apriltag photos: %d, worst corner difference %.4f px, %d of %d coordinates within 0.1 px\n",
      photos, worst, within, coordinates);
  EXPECT_EQ(photos, 3);
  // The same tags and ids everywhere. Corners: all but a few within apriltag's own 0.1 px; the rest
  // differ because OpenCV's JPEG decoder (libjpeg-turbo) and apriltag's pjpeg decode a few pixel
  // values differently, which moves an unrefined corner by up to 0.14 px.
  EXPECT_GE(within, coordinates * 97 / 100);
  EXPECT_LE(worst, 0.2);
}

TEST(RealImages, AnImageWithoutATargetGivesNoDetections) {
  if (!RealData()) GTEST_SKIP() << "ORTHOCAL_REALDATA is not set; skipping the no-target image";
  const fs::path path = fs::path(RealData()) / "opencv/left01.jpg";  // a chessboard, no tags
  if (!fs::exists(path)) GTEST_SKIP() << path << " is missing";
  const BoardDetector detector{target::BoardGeometry(KalibrGrid(6, 6))};
  const ImageDetection d = detector.Detect(io::ReadGrayImage(path.string()));
  EXPECT_EQ(d.tags_detected, 0);
  EXPECT_TRUE(d.corners.empty());
}

}  // namespace
}  // namespace orthocal::detect

namespace orthocal::detect {
namespace {

TEST(PoseWarning, FlagsTooFewOrCollinearTags) {
  const target::BoardGeometry board(KalibrGrid(6, 6));
  EXPECT_EQ(PoseWarning(board, {}), "no tags found");
  EXPECT_THAT(PoseWarning(board, {14}), ::testing::HasSubstr("only 1 tag"));
  EXPECT_THAT(PoseWarning(board, {6, 7, 9, 11}), ::testing::HasSubstr("one row"));
  EXPECT_THAT(PoseWarning(board, {2, 8, 32}), ::testing::HasSubstr("one column"));
  EXPECT_EQ(PoseWarning(board, {0, 7}), "");
  EXPECT_EQ(PoseWarning(board, {0, 1, 6}), "");
}

// A flat's window: an 8-bit flat of 120.4 DN with 3 DN of noise, some hot pixels at full scale
// and some dead ones. The 15 × 15 trimmed mean is within a fraction of a DN and at least twice as
// steady as the 5 × 5 median a white gap takes; the hot pixels are counted as clipped, the dead
// ones trimmed away.
TEST(SampleFlat, AWideTrimmedMeanIsSteadierThanAMedianAndIgnoresBadPixels) {
  std::mt19937 rng(7);
  std::normal_distribution<double> noise(0.0, 3.0);
  cv::Mat flat(200, 200, CV_8UC1);
  for (int y = 0; y < flat.rows; ++y) {
    for (int x = 0; x < flat.cols; ++x)
      flat.at<uchar>(y, x) = cv::saturate_cast<uchar>(std::lround(120.4 + noise(rng)));
  }
  std::uniform_int_distribution<int> where(0, 199);
  for (int i = 0; i < 60; ++i) flat.at<uchar>(where(rng), where(rng)) = i % 2 ? 255 : 3;
  double mean2 = 0, median2 = 0;
  int clipped = 0, n = 0;
  for (int y = 20; y < 180; y += 16) {
    for (int x = 20; x < 180; x += 16) {
      const auto wide = SampleFlat(flat, x, y, &clipped);
      const auto narrow = SampleWindowMedian(flat, x, y, nullptr);
      ASSERT_TRUE(wide && narrow);
      mean2 += std::pow(*wide - 120.4, 2), median2 += std::pow(*narrow - 120.4, 2), ++n;
    }
  }
  const double wide_rms = std::sqrt(mean2 / n), narrow_rms = std::sqrt(median2 / n);
  std::printf("15 x 15 trimmed mean %.3f DN RMS, 5 x 5 median %.3f DN RMS\n", wide_rms, narrow_rms);
  EXPECT_LT(wide_rms, 0.4);
  EXPECT_LT(wide_rms, 0.5 * narrow_rms);
  EXPECT_GT(clipped, 0);  // a hot pixel inside some window
  // At the image's corner the window is cut, and still gives the flat's value.
  const auto corner = SampleFlat(flat, 0, 0, nullptr);
  ASSERT_TRUE(corner);
  EXPECT_NEAR(*corner, 120.4, 1.5);
}

}  // namespace
}  // namespace orthocal::detect
