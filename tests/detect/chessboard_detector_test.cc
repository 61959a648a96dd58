// Chessboards: OpenCV finds the grid, orthocal refines every inner corner on the pixels and
// checks it against its neighbours. Truth: the simulator's projection of every inner corner
// (rendered views, pinhole and fisheye, turned and tilted), and on camodocal's real fisheye
// views, OpenCV's own detectors' counts.

#include "orthocal/detect/chessboard_detector.h"

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "orthocal/sim/ground_truth.h"
#include "orthocal/sim/scene.h"
#include "orthocal/sim/simulate.h"
#include "support/rendered_view.h"
#include "test_support.h"

namespace orthocal::detect {
namespace {

namespace fs = std::filesystem;

sim::Scene ChessboardScene(bool fisheye) {
  return sim::ParseScene(
      testing::SweepSceneJson(R"({"type": "chessboard", "cols": 9, "rows": 6, "square": 0.05})",
                              fisheye, fisheye ? 0.45 : 0.95, 3),
      "scene", ".");
}

struct Scored {
  int corners = 0, far_off = 0, dropped = 0;
  double rms = 0, max = 0;
};

// Each detected corner against the nearest true inner corner (OpenCV may number the board from
// either end), brute force over all of them.
Scored Score(const sim::Scene& scene, const ImageDetection& d) {
  const sim::CameraTruth truth(scene);
  const target::BoardGeometry board(scene.target);
  std::vector<Eigen::Vector2d> truths;
  for (const target::BoardCorner& c : board.corners()) {
    if (const auto z = truth.PixelOfBoard(Eigen::Vector2d(c.x, c.y), 1.0)) truths.push_back(*z);
  }
  Scored s;
  s.dropped = d.corners_dropped;
  double sum2 = 0;
  for (const DetectedCorner& c : d.corners) {
    double e = 1e9;
    for (const Eigen::Vector2d& z : truths)
      e = std::min(e, (Eigen::Vector2d(c.pixel_x, c.pixel_y) - z).norm());
    ++s.corners;
    s.far_off += e > 1.0 ? 1 : 0;
    s.max = std::max(s.max, e);
    sum2 += e * e;
  }
  s.rms = s.corners ? std::sqrt(sum2 / s.corners) : 0;
  return s;
}

class RenderedChessboard : public ::testing::TestWithParam<bool> {};

// Turned and tilted to 50°: every corner within 1 px of the truth, at most three dropped per
// view, and orthocal's corners nearer the truth than OpenCV's sample's (findChessboardCorners +
// cornerSubPix) on the views both find.
TEST_P(RenderedChessboard, EveryCornerNearTheTruthAndNearerThanCornerSubPix) {
  const bool fisheye = GetParam();
  const Eigen::Vector3d poses[] = {{0, 0, 10},     {35, 0, 30}, {0, -40, 60},
                                   {-30, 25, 100}, {50, 0, 0},  {0, 50, 200}};
  double sum2_orthocal = 0, sum2_classic = 0;
  int n_orthocal = 0, n_classic = 0, found = 0;
  for (const Eigen::Vector3d& r : poses) {
    sim::Scene scene = ChessboardScene(fisheye);
    scene.rotation_deg = r;
    const cv::Mat image = testing::RenderBoardImage(scene, 9);
    target::TargetSpec classic = scene.target;
    classic.detector = "classic";
    const Scored o = Score(scene, DetectChessboard(image, scene.target));
    const Scored c = Score(scene, DetectChessboard(image, classic));
    std::printf(
        "%s, rotation (%3.0f, %3.0f, %3.0f): orthocal %2d corners (%d dropped), rms %.4f "
        "max %.3f px; classic %2d, rms %.4f max %.3f px\n",
        fisheye ? "fisheye" : "pinhole", r.x(), r.y(), r.z(), o.corners, o.dropped, o.rms, o.max,
        c.corners, c.rms, c.max);
    EXPECT_EQ(o.far_off, 0) << r.transpose();
    if (o.corners == 0) continue;
    ++found;
    EXPECT_LE(o.dropped, 3) << r.transpose();
    EXPECT_EQ(o.corners + o.dropped, scene.target.tag_count());
    if (c.corners == 0) continue;
    sum2_orthocal += o.rms * o.rms * o.corners;
    n_orthocal += o.corners;
    sum2_classic += c.rms * c.rms * c.corners;
    n_classic += c.corners;
  }
  EXPECT_GE(found, 5);
  ASSERT_GT(n_classic, 0);
  const double rms_o = std::sqrt(sum2_orthocal / n_orthocal),
               rms_c = std::sqrt(sum2_classic / n_classic);
  std::printf("views both found: orthocal rms %.4f px, classic %.4f px\n", rms_o, rms_c);
  EXPECT_LT(rms_o, rms_c);
  EXPECT_LE(rms_o, 0.05);  // the noise floor here: 0.042 pinhole, 0.037 fisheye
}

INSTANTIATE_TEST_SUITE_P(Lenses, RenderedChessboard, ::testing::Values(false, true),
                         [](const auto& info) { return info.param ? "KannalaBrandt" : "Pinhole"; });

// A fisheye view (the 4th of fisheye_kb_30's generated poses, with a 9 × 6 board of 3 cm
// squares) whose board the image circle's edge cuts and shears: a corner whose edges cross so
// steeply that their offsets' errors place it to worse than 0.2 px is dropped. It came out
// 1.65 px from the truth in the generated set before.
TEST(Chessboard, ASteepCornerAtTheImageCircleIsDroppedNotKeptFarOff) {
  const sim::Scene scene = sim::ParseScene(R"({
    "type": "camera",
    "target": {"type": "chessboard", "cols": 9, "rows": 6, "square": 0.03},
    "camera": {"width": 800, "height": 640, "fx": 300.0, "fy": 300.5, "cx": 401.3, "cy": 318.2,
               "model": "kannala_brandt", "k1": 0.02, "k2": -0.01, "k3": 0.004, "k4": -0.001},
    "pose": {"distance": 0.2982399741749974,
             "rotation_deg": [-39.867440787286135, 9.822430772330877, -1.5000033622546134],
             "offset": [0.0624138571115717, -0.17488476563837863]},
    "levels": [1.0], "black_reflectance": 0.05, "vignetting": {"v2": -0.35, "v4": 0.04},
    "response": {"model": "gamma", "gamma": 2.2, "gain": 230.0, "dark": 6.0},
    "noise": {"read": 1.5, "electrons_per_dn": 4.0, "seed": 2028}, "blur_sigma": 0.7,
    "supersample": 4})",
                                           "scene", ".");
  const sim::CameraTruth truth(scene);
  const target::BoardGeometry board(scene.target);
  // The noise of `orthocal simulate`'s first image with the scene's seed, 2028: OpenCV's grid
  // search finds this board under few noise draws (1 of the 6 tried), this one among them.
  std::uint64_t z = 2028 * 0x9E3779B97F4A7C15ULL + 1;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  const cv::Mat image =
      sim::ExposeImage(truth, sim::RenderReflectance(truth, board, 1.0, false), 1.0, z ^ (z >> 31));
  const Scored o = Score(scene, DetectChessboard(image, scene.target));
  std::printf("the cut fisheye view: %d corners (%d dropped), rms %.4f max %.3f px\n", o.corners,
              o.dropped, o.rms, o.max);
  EXPECT_GE(o.corners, 20);
  // Measured 0.53 px; 1.00 px with the steep corner kept (and 1.65 px in the 30-view set).
  EXPECT_LE(o.max, 0.75);
}

// A fisheye view (the 21st of fisheye_kb_30's generated poses, with a 9 × 6 board of 3 cm
// squares) whose rows bend too far for OpenCV's detectors, which find none of it: the grid is
// grown from the part OpenCV's sector-based search follows, and every corner kept is near the
// truth.
TEST(Chessboard, ABoardBentPastOpenCVsSearchesIsGrownFromItsPart) {
  sim::Scene scene = sim::ParseScene(R"({
    "type": "camera",
    "target": {"type": "chessboard", "cols": 9, "rows": 6, "square": 0.03},
    "camera": {"width": 800, "height": 640, "fx": 300.0, "fy": 300.5, "cx": 401.3, "cy": 318.2,
               "model": "kannala_brandt", "k1": 0.02, "k2": -0.01, "k3": 0.004, "k4": -0.001},
    "pose": {"distance": 0.17959204903654422,
             "rotation_deg": [-4.483775271400522, 16.87303595401505, 11.390754992470265],
             "offset": [-0.18962639967917308, 0.15128206209320375]},
    "levels": [1.0], "black_reflectance": 0.05, "vignetting": {"v2": -0.35, "v4": 0.04},
    "response": {"model": "gamma", "gamma": 2.2, "gain": 230.0, "dark": 6.0},
    "noise": {"read": 1.5, "electrons_per_dn": 4.0, "seed": 2028}, "blur_sigma": 0.7,
    "supersample": 4})",
                                     "scene", ".");
  // Noise draws 1 and 2 are grown (36 and 35 corners), 3 is not (its seed grid does not grow to
  // the board); each search that fails costs OpenCV's quadrilateral search seconds, so one here.
  const cv::Mat image = testing::RenderBoardImage(scene, 1);
  target::TargetSpec sb = scene.target;
  sb.detector = "sb";
  EXPECT_TRUE(DetectChessboard(image, sb).corners.empty());
  const ImageDetection d = DetectChessboard(image, scene.target);
  const Scored o = Score(scene, d);
  std::printf("orthocal %d corners (%d dropped), rms %.4f max %.3f px\n", o.corners, o.dropped,
              o.rms, o.max);
  EXPECT_EQ(o.far_off, 0);
  EXPECT_GE(o.corners, 30);
  EXPECT_EQ(o.corners + o.dropped, 54);
  // The same image, the same corners (the sector-based search's random draws are seeded).
  const ImageDetection again = DetectChessboard(image, scene.target);
  ASSERT_EQ(again.corners.size(), d.corners.size());
  for (size_t i = 0; i < d.corners.size(); ++i) {
    EXPECT_EQ(again.corners[i].pixel_x, d.corners[i].pixel_x);
    EXPECT_EQ(again.corners[i].tag_id, d.corners[i].tag_id);
  }
}

// camodocal's 63 real fisheye views (9 × 6 inner corners, the board often filling the frame's
// edge): OpenCV's sector-based detector alone finds 58, its quadrilateral search 60; orthocal
// finds all 63, and keeps at least 40 of the 54 corners in each.
TEST(Chessboard, FindsTheBoardInEveryCamodocalView) {
  const char* root = std::getenv("ORTHOCAL_REALDATA");
  if (!root) GTEST_SKIP() << "ORTHOCAL_REALDATA is not set; skipping camodocal's chessboards";
  const fs::path dir = fs::path(root) / "camodocal";
  if (!fs::exists(dir / "img0.png")) GTEST_SKIP() << dir << " has no img0.png";
  target::TargetSpec spec;
  spec.type = "chessboard";
  spec.cols = 9;
  spec.rows = 6;
  spec.square = 0.12;
  int views = 0, found = 0, corners = 0, dropped = 0;
  for (const auto& entry : fs::directory_iterator(dir)) {
    if (entry.path().extension() != ".png") continue;
    const cv::Mat image = cv::imread(entry.path().string(), cv::IMREAD_GRAYSCALE);
    ASSERT_FALSE(image.empty()) << entry.path();
    const ImageDetection d = DetectChessboard(image, spec);
    ++views;
    found += d.corners.empty() ? 0 : 1;
    corners += static_cast<int>(d.corners.size());
    dropped += d.corners_dropped;
    const int kept = static_cast<int>(d.corners.size());
    EXPECT_GE(kept, 40) << entry.path();
    EXPECT_EQ(kept + d.corners_dropped, kept == 0 ? 0 : 54) << entry.path();
  }
  std::printf("camodocal: the board in %d of %d views, %d corners kept, %d dropped\n", found, views,
              corners, dropped);
  EXPECT_EQ(views, 63);
  EXPECT_EQ(found, 63);
  EXPECT_LE(dropped, corners / 15);
}

}  // namespace
}  // namespace orthocal::detect
