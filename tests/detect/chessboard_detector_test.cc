// Chessboards: OpenCV finds the grid, orthocal refines every inner corner on the pixels and
// checks it against its neighbours. Truth: the simulator's projection of every inner corner
// (rendered views, pinhole and fisheye, turned and tilted), and on camodocal's real fisheye
// views, OpenCV's own detectors' counts.

#include "orthocal/detect/chessboard_detector.h"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "orthocal/sim/ground_truth.h"
#include "orthocal/sim/scene.h"
#include "orthocal/sim/simulate.h"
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
    const sim::CameraTruth truth(scene);
    const target::BoardGeometry board(scene.target);
    const cv::Mat image =
        sim::ExposeImage(truth, sim::RenderReflectance(truth, board, 1.0, false), 1.0, 9);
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
