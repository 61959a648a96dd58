// ChArUco boards: OpenCV finds the markers, orthocal places, refines and checks every inner
// corner. Truth: OpenCV's own drawing of the board (cv::aruco::CharucoBoard::draw), and the
// simulator's projection of every inner corner in rendered views, pinhole and fisheye, turned,
// tilted and cut by the frame's edge; OpenCV's interpolateCornersCharuco on the same images.

#include "orthocal/detect/charuco_detector.h"

#include <cmath>
#include <cstdio>
#include <map>
#include <string>

#include <gtest/gtest.h>
#include <opencv2/aruco/charuco.hpp>

#include "orthocal/sim/ground_truth.h"
#include "orthocal/sim/scene.h"
#include "orthocal/sim/simulate.h"
#include "orthocal/target/aruco_dictionary.h"
#include "orthocal/target/target_render.h"
#include "support/rendered_view.h"
#include "test_support.h"

namespace orthocal::detect {
namespace {

target::TargetSpec Charuco(int squares_x, int squares_y, double square, double marker,
                           const std::string& dictionary) {
  return target::ParseTargetSpec(
      R"({"type": "charuco", "squares_x": )" + std::to_string(squares_x) + R"(, "squares_y": )" +
          std::to_string(squares_y) + R"(, "square": )" + std::to_string(square) +
          R"(, "marker": )" + std::to_string(marker) + R"(, "dictionary": ")" + dictionary +
          R"("})",
      "test");
}

// orthocal's drawing of the board is OpenCV's, pixel for pixel, where a marker's cells span
// whole pixels (OpenCV draws them by nearest-neighbour scaling) and its float arithmetic is
// exact: an odd and an even number of rows (OpenCV 4.6 lays both out from the top left), three
// dictionaries.
TEST(CharucoBoard, DrawsAsOpenCVDrawsIt) {
  struct Case {
    int sx, sy;
    double square, marker;
    const char* dictionary;
    double px_per_unit;
  };
  for (const Case& k :
       {Case{8, 6, 0.04, 0.03, "DICT_4X4_50", 1600}, Case{5, 7, 0.035, 0.021, "DICT_5X5_100", 2000},
        Case{11, 8, 80, 64, "DICT_6X6_250", 1}}) {
    const target::TargetSpec spec = Charuco(k.sx, k.sy, k.square, k.marker, k.dictionary);
    const target::BoardGeometry board(spec);
    const cv::Mat ours = target::RenderTargetImage(board, k.px_per_unit, 0.0);
    const cv::Ptr<cv::aruco::CharucoBoard> theirs = cv::aruco::CharucoBoard::create(
        k.sx, k.sy, static_cast<float>(k.square), static_cast<float>(k.marker),
        cv::aruco::getPredefinedDictionary(target::GetArucoDictionary(k.dictionary).opencv_id));
    cv::Mat drawn;
    theirs->draw(ours.size(), drawn, 0, 1);
    ASSERT_EQ(drawn.size(), ours.size()) << k.dictionary;
    EXPECT_EQ(cv::countNonZero(drawn != ours), 0) << k.sx << " x " << k.sy << " " << k.dictionary;
    // The corners are OpenCV's chessboardCorners, y turned up: id i at (x, H − y).
    ASSERT_EQ(theirs->chessboardCorners.size(), board.corners().size());
    for (size_t i = 0; i < board.corners().size(); ++i) {
      EXPECT_NEAR(board.corners()[i].x, theirs->chessboardCorners[i].x, 1e-6);
      EXPECT_NEAR(board.corners()[i].y, k.sy * k.square - theirs->chessboardCorners[i].y, 1e-6);
    }
  }
}

struct Scored {
  int opencv = 0, both = 0, ours = 0, far_off = 0, invented = 0;
  double sum2_ours = 0, sum2_opencv = 0, max = 0;
  double worst = 0;  // of all orthocal's corners
};

// orthocal's corners against the truth by id; OpenCV's as well, and which of them orthocal has.
void Score(const sim::Scene& scene, const ImageDetection& ours, const ImageDetection& opencv,
           Scored* s) {
  const sim::CameraTruth truth(scene);
  const target::BoardGeometry board(scene.target);
  const auto true_pixel = [&](const DetectedCorner& c) {
    return truth.PixelOfBoard(Eigen::Vector2d(c.board_x, c.board_y), 1.0);
  };
  std::map<int, Eigen::Vector2d> mine;
  for (const DetectedCorner& c : ours.corners) {
    const auto z = true_pixel(c);
    const bool inside = z && z->x() > -0.5 && z->y() > -0.5 && z->x() < scene.camera.width - 0.5 &&
                        z->y() < scene.camera.height - 0.5;
    s->invented += inside ? 0 : 1;
    if (!z) continue;
    const double e = (Eigen::Vector2d(c.pixel_x, c.pixel_y) - *z).norm();
    s->far_off += e > 1.0 ? 1 : 0;
    s->worst = std::max(s->worst, e);
    mine[c.tag_id] = Eigen::Vector2d(c.pixel_x, c.pixel_y);
    ++s->ours;
  }
  for (const DetectedCorner& c : opencv.corners) {
    const auto z = true_pixel(c);
    if (!z) continue;
    ++s->opencv;
    s->sum2_opencv += (Eigen::Vector2d(c.pixel_x, c.pixel_y) - *z).squaredNorm();
    const auto m = mine.find(c.tag_id);
    if (m == mine.end()) continue;
    ++s->both;
    const double e = (m->second - *z).norm();
    s->sum2_ours += e * e;
    s->max = std::max(s->max, e);
  }
}

class RenderedCharuco : public ::testing::TestWithParam<bool> {};

// Turned and tilted to 50°, an 8 × 6 board of 5 cm squares and 3.75 cm markers (30–40 px
// squares): no corner of orthocal's more than 1 px from the truth, at least 90 % of those
// OpenCV's interpolateCornersCharuco finds found as well, and nearer the truth than OpenCV's.
TEST_P(RenderedCharuco, TheCornersOpenCVFindsNearerTheTruth) {
  const bool fisheye = GetParam();
  const Eigen::Vector3d poses[] = {{0, 0, 10},     {35, 0, 30}, {0, -40, 60},
                                   {-30, 25, 100}, {50, 0, 0},  {0, 50, 200}};
  Scored s;
  for (const Eigen::Vector3d& r : poses) {
    sim::Scene scene = sim::ParseScene(
        testing::SweepSceneJson(R"({"type": "charuco", "squares_x": 8, "squares_y": 6,
            "square": 0.05, "marker": 0.0375, "dictionary": "DICT_4X4_50"})",
                                fisheye, fisheye ? 0.45 : 0.95, 3),
        "scene", ".");
    scene.rotation_deg = r;
    const cv::Mat image = testing::RenderBoardImage(scene, 9);
    target::TargetSpec opencv = scene.target;
    opencv.detector = "opencv";
    Scored view;
    Score(scene, DetectCharuco(image, scene.target), DetectCharuco(image, opencv), &view);
    std::printf(
        "%s, rotation (%3.0f, %3.0f, %3.0f): OpenCV %2d corners, orthocal %2d (%2d of "
        "OpenCV's), the farthest %.3f px off\n",
        fisheye ? "fisheye" : "pinhole", r.x(), r.y(), r.z(), view.opencv, view.ours, view.both,
        view.worst);
    s.opencv += view.opencv;
    s.both += view.both;
    s.ours += view.ours;
    s.far_off += view.far_off;
    s.invented += view.invented;
    s.sum2_ours += view.sum2_ours;
    s.sum2_opencv += view.sum2_opencv;
    s.max = std::max(s.max, view.max);
  }
  const double rms_ours = std::sqrt(s.sum2_ours / std::max(1, s.both)),
               rms_opencv = std::sqrt(s.sum2_opencv / std::max(1, s.opencv));
  std::printf(
      "OpenCV %d corners, rms %.4f px; orthocal %d of them, rms %.4f max %.3f px (%d in "
      "all)\n",
      s.opencv, rms_opencv, s.both, rms_ours, s.max, s.ours);
  EXPECT_EQ(s.far_off, 0);
  EXPECT_EQ(s.invented, 0);
  EXPECT_GE(s.both, 0.9 * s.opencv);
  EXPECT_LT(rms_ours, 0.5 * rms_opencv);
  EXPECT_LE(rms_ours, 0.045);  // measured 0.031 pinhole, 0.035 fisheye
}

INSTANTIATE_TEST_SUITE_P(Lenses, RenderedCharuco, ::testing::Values(false, true),
                         [](const auto& info) { return info.param ? "KannalaBrandt" : "Pinhole"; });

// A board half out of the frame: the corners its markers name, each at its own place (ids from
// the markers, not from a grid that could be counted from the wrong end), none outside the
// image.
TEST(Charuco, APartialBoardGivesTheCornersInViewAndNoOthers) {
  sim::Scene scene =
      sim::ParseScene(testing::SweepSceneJson(R"({"type": "charuco", "squares_x": 8, "squares_y": 6,
          "square": 0.05, "marker": 0.0375, "dictionary": "DICT_4X4_50"})",
                                              false, 0.7, 3),
                      "scene", ".");
  for (const Eigen::Vector2d& offset :
       {Eigen::Vector2d(0.35, 0.0), Eigen::Vector2d(-0.3, 0.2), Eigen::Vector2d(0.0, -0.25)}) {
    scene.offset = offset;
    scene.rotation_deg = Eigen::Vector3d(10, -15, 20);
    const cv::Mat image = testing::RenderBoardImage(scene, 4);
    Scored s;
    target::TargetSpec opencv = scene.target;
    opencv.detector = "opencv";
    Score(scene, DetectCharuco(image, scene.target), DetectCharuco(image, opencv), &s);
    std::printf("offset (%5.2f, %5.2f): orthocal %d corners, OpenCV %d, %d of them both\n",
                offset.x(), offset.y(), s.ours, s.opencv, s.both);
    EXPECT_GE(s.ours, 8) << offset.transpose();
    EXPECT_LT(s.ours, scene.target.tag_count()) << offset.transpose();
    EXPECT_EQ(s.far_off, 0) << offset.transpose();
    EXPECT_EQ(s.invented, 0) << offset.transpose();
  }
}

// Bad specs are refused with the field named.
TEST(CharucoSpec, RefusesWhatCannotBeDrawnOrRead) {
  const auto error = [](const std::string& text) {
    try {
      target::ParseTargetSpec(text, "spec.json");
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  const std::string base =
      R"({"type": "charuco", "squares_x": 8, "squares_y": 6, "square": 0.04, )";
  EXPECT_NE(error(base + R"("marker": 0.04, "dictionary": "DICT_4X4_50"})").find("marker"),
            std::string::npos);
  EXPECT_NE(error(base + R"("marker": 0.03, "dictionary": "DICT_4X4_5"})").find("DICT_4X4_50"),
            std::string::npos);
  // 24 markers on an 8 × 6 board; tag16h5 has 30, so 10 × 7 (35) does not fit.
  EXPECT_NE(error(R"({"type": "charuco", "squares_x": 10, "squares_y": 7, "square": 0.04,
                      "marker": 0.03, "dictionary": "DICT_APRILTAG_16h5"})")
                .find("needs 35 markers"),
            std::string::npos);
  EXPECT_NE(error(base + R"("marker": 0.03, "dictionary": "DICT_4X4_50", "detector": "sb"})")
                .find("detector"),
            std::string::npos);
  EXPECT_NE(error(base + R"("dictionary": "DICT_4X4_50"})").find("marker"), std::string::npos);
  // A good one reads back from its own JSON.
  const target::TargetSpec spec =
      target::ParseTargetSpec(base + R"("marker": 0.03, "dictionary": "DICT_4X4_50"})", "spec");
  const target::TargetSpec again = target::ParseTargetSpec(target::ToJson(spec), "again");
  EXPECT_EQ(again.cols, 7);
  EXPECT_EQ(again.rows, 5);
  EXPECT_EQ(again.marker, 0.03);
  EXPECT_EQ(again.dictionary, "DICT_4X4_50");
  EXPECT_EQ(again.tag_count(), 35);
}

}  // namespace
}  // namespace orthocal::detect
