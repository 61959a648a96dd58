#include "orthocal/target/target_render.h"

#include <cmath>
#include <cstdio>
#include <map>
#include <memory>

#include <apriltag/apriltag.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <opencv2/core.hpp>

#include "test_support.h"

namespace orthocal::target {
namespace {

using ::orthocal::testing::ErrorOf;
using ::testing::HasSubstr;

struct Detection {
  int id;
  double corners[4][2];
};

std::vector<Detection> Detect(const cv::Mat& gray, int border_bits) {
  // The library's own detection family: tag36h11, widened for a 2-bit border.
  const std::shared_ptr<apriltag_family> family = CreateDetectionFamily("tag36h11", border_bits);
  apriltag_detector_t* td = apriltag_detector_create();
  apriltag_detector_add_family_bits(td, family.get(), 1);
  td->quad_decimate = 1.0;
  td->nthreads = 1;
  image_u8_t im = {gray.cols, gray.rows, static_cast<int32_t>(gray.step),
                   const_cast<uint8_t*>(gray.data)};
  zarray_t* found = apriltag_detector_detect(td, &im);
  std::vector<Detection> out;
  for (int i = 0; i < zarray_size(found); ++i) {
    apriltag_detection_t* d;
    zarray_get(found, i, &d);
    Detection det{d->id, {}};
    for (int k = 0; k < 4; ++k) {
      det.corners[k][0] = d->p[k][0];
      det.corners[k][1] = d->p[k][1];
    }
    out.push_back(det);
  }
  apriltag_detections_destroy(found);
  apriltag_detector_destroy(td);
  return out;
}

class RenderedBoard : public ::testing::TestWithParam<int> {};

// Drawn upright, libapriltag reads every tag with its id, and its corner k is board corner k.
TEST_P(RenderedBoard, DetectsEveryTagWithTheBoardsCornerOrder) {
  TargetSpec spec;
  spec.border_bits = GetParam() == 1 ? 1 : 2;
  spec.corner_squares = GetParam() == 3;
  spec.first_id = 3;
  const BoardGeometry board(spec);
  const double ppu = 8.0 / board.cell_size();  // 8 px per cell
  const cv::Mat image = RenderTargetImage(board, ppu);
  const double margin = board.quiet_zone();
  const std::vector<Detection> found = Detect(image, spec.border_bits);
  // Plain libapriltag loses a few tags whose corners touch corner squares (the detector of
  // issue 4 recovers them); without squares it finds every one.
  if (spec.corner_squares) {
    ASSERT_GE(found.size(), 30u);
  } else {
    ASSERT_EQ(found.size(), 36u);
  }
  Eigen::Vector2d mean_offset = Eigen::Vector2d::Zero();
  std::map<int, int> count;
  double worst = 0.0;
  for (const Detection& d : found) {
    ++count[d.id];
    ASSERT_TRUE(board.HasTag(d.id)) << d.id;
    for (int k = 0; k < 4; ++k) {
      const BoardCorner c = board.Corner(d.id, k);
      // OpenCV convention: pixel j's centre is at board x = left + (j + 0.5)/ppu.
      const double u = (c.x - (board.min_x() - margin)) * ppu - 0.5;
      const double v = ((board.max_y() + margin) - c.y) * ppu - 0.5;
      // libapriltag's native corners are half a pixel from OpenCV's (MANIFEST.md, apriltag#121).
      worst = std::max(worst, std::hypot(d.corners[k][0] - (u + 0.5), d.corners[k][1] - (v + 0.5)));
      mean_offset += Eigen::Vector2d(d.corners[k][0] - (u + 0.5), d.corners[k][1] - (v + 0.5)) /
                     (4.0 * found.size());
    }
  }
  for (const auto& [id, n] : count) EXPECT_EQ(n, 1) << id;
  // Sharp rendered edges: libapriltag's own quad fit lands within a fraction of a pixel; a wrong
  // corner order would be a whole tag (80 px) away.
  EXPECT_LT(worst, 0.5);
  // On average the native corners sit half a pixel from OpenCV's convention; what is left is
  // libapriltag's own small bias (apriltag#334).
  EXPECT_LT(mean_offset.norm(), 0.15) << mean_offset.transpose();
}

// 1: AprilRobotics 1-bit border; 2: Kalibr 2-bit border; 3: 2-bit with corner squares.
INSTANTIATE_TEST_SUITE_P(BorderStyles, RenderedBoard, ::testing::Values(1, 2, 3));

TEST(TargetRender, PixelsAreAreaAverages) {
  TargetSpec spec;
  spec.rows = 1;
  spec.cols = 1;
  spec.corner_squares = false;
  spec.border_bits = 2;
  const BoardGeometry board(spec);
  // 2.5 px per cell: cell edges fall on pixel centres and between them.
  const double ppu = 2.5 / board.cell_size();
  const cv::Mat image = RenderTargetImage(board, ppu, 4.2 * board.cell_size());
  // The black square starts 4.2 cells = 10.5 px from the image's left edge, i.e. at x = 10.0 in
  // OpenCV's convention (pixel j covers [j − ½, j + ½]). Pixel 10 is half black: 127.5, which
  // the 4 x 4 samples reproduce exactly; pixel 9 is white, pixel 11 black.
  const int row = image.rows / 2;
  EXPECT_EQ(image.at<uchar>(row, 9), 255);
  EXPECT_EQ(image.at<uchar>(row, 10), 128);
  EXPECT_EQ(image.at<uchar>(row, 11), 0);
}

TEST(TargetRender, VectorOutputIsTrueScale) {
  const BoardGeometry board{TargetSpec{}};
  const std::string svg = RenderTargetSvg(board);
  // 6·88 + 5·26.4 = 660 mm of tags, 2·26.4 of corner squares, 2·26.4 of quiet zone.
  EXPECT_THAT(svg, HasSubstr("width=\"765.600mm\""));
  EXPECT_THAT(svg, HasSubstr("each tag's black square 88.00 mm"));
  const std::string pdf = RenderTargetPdf(board, "none");
  EXPECT_EQ(pdf.rfind("%PDF-1.4", 0), 0u);
  EXPECT_THAT(pdf, HasSubstr("/MediaBox [0 0 2170.205"));  // 765.6 mm in points
  EXPECT_THAT(pdf, HasSubstr("%%EOF"));
  TargetSpec small;
  small.tag_size = 0.02;
  EXPECT_THAT(RenderTargetPdf(BoardGeometry(small), "A4"),
              HasSubstr("/MediaBox [0 0 595.276 841.890]"));
  EXPECT_THAT(ErrorOf([&] { RenderTargetPdf(board, "A4"); }), HasSubstr("does not fit A4"));
  EXPECT_THAT(ErrorOf([&] { RenderTargetSvg(board, "B5"); }), HasSubstr("paper size 'B5' unknown"));
  TargetSpec pixels;
  pixels.units = "px";
  EXPECT_THAT(ErrorOf([&] { RenderTargetSvg(BoardGeometry(pixels)); }),
              HasSubstr("no physical size"));
}

TEST(TargetRender, DisplayImageUsesTheWhiteLevel) {
  const BoardGeometry board{TargetSpec{}};
  const cv::Mat image = RenderDisplayImage(board, 640, 360, 128);
  EXPECT_EQ(image.cols, 640);
  EXPECT_EQ(image.rows, 360);
  double lo, hi;
  cv::minMaxLoc(image, &lo, &hi);
  EXPECT_EQ(lo, 0);
  EXPECT_EQ(hi, 128);
  EXPECT_EQ(image.at<uchar>(0, 0), 128);  // the margin is white
  EXPECT_THAT(ErrorOf([&] { RenderDisplayImage(board, 640, 360, 300); }), HasSubstr("white level"));
}

}  // namespace
}  // namespace orthocal::target
