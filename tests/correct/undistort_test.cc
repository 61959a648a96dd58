// Undistortion against the simulator's ground truth.
#include "orthocal/correct/undistort.h"

#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>

#include <Eigen/Dense>
#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "orthocal/core/error.h"
#include "orthocal/detect/capture_manifest.h"
#include "orthocal/detect/manifest_detection.h"
#include "orthocal/plane/calibration.h"
#include "orthocal/plane/plane_file.h"
#include "orthocal/sim/ground_truth.h"
#include "orthocal/sim/scene.h"
#include "orthocal/sim/simulate.h"
#include "plane/strong_barrel_scene.h"

namespace orthocal::correct {
namespace {

namespace fs = std::filesystem;

class Undistort : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    scene_ = new sim::Scene(sim::ParseScene(StrongBarrelScene(true, true), "scene", "."));
    const std::string manifest = CachedSimulation(StrongBarrelScene(true, true), "barrel");
    dir_ = new fs::path(fs::path(manifest).parent_path());
    truth_ = new sim::CameraTruth(*scene_);
    const plane::Calibration cal =
        plane::Calibrate(detect::DetectManifest(detect::LoadManifest(manifest)));
    model_ = new model::PlaneModel(plane::ModelOf(cal));
  }
  static void TearDownTestSuite() {
    delete model_;
    delete truth_;
    delete dir_;
    delete scene_;
  }
  static cv::Point2d Bilinear(const cv::Mat& mx, const cv::Mat& my, double x, double y) {
    const int x0 = static_cast<int>(std::floor(x)), y0 = static_cast<int>(std::floor(y));
    const double fx = x - x0, fy = y - y0;
    auto at = [&](const cv::Mat& m, int yy, int xx) {
      return static_cast<double>(m.at<float>(yy, xx));
    };
    auto lerp = [&](const cv::Mat& m) {
      return (1 - fy) * ((1 - fx) * at(m, y0, x0) + fx * at(m, y0, x0 + 1)) +
             fy * ((1 - fx) * at(m, y0 + 1, x0) + fx * at(m, y0 + 1, x0 + 1));
    };
    return {lerp(mx), lerp(my)};
  }
  static sim::Scene* scene_;
  static fs::path* dir_;
  static sim::CameraTruth* truth_;
  static model::PlaneModel* model_;
};
sim::Scene* Undistort::scene_ = nullptr;
fs::path* Undistort::dir_ = nullptr;
sim::CameraTruth* Undistort::truth_ = nullptr;
model::PlaneModel* Undistort::model_ = nullptr;

// Camera frame: board point b appears at H·b in the output, so straight board lines are straight.
// The map at H·b must point at b's true pixel.
UndistortOptions WithFloatMaps() {
  UndistortOptions o;
  o.float_maps = true;
  return o;
}

TEST_F(Undistort, CameraFrameSendsEveryBoardPointToItsHomographyImage) {
  const Undistorter u(*model_, WithFloatMaps());
  double sum2 = 0;
  int n = 0;
  for (int j = 0; j <= 20; ++j) {
    for (int i = 0; i <= 20; ++i) {
      // Strictly inside the box, so that every pixel the bilinear sample reads is calibrated.
      const Eigen::Vector2d f = Eigen::Vector2d(0.01, 0.01) + 0.98 * Eigen::Vector2d(i, j) / 20.0;
      const Eigen::Vector2d b =
          model_->board_min + (model_->board_max - model_->board_min).cwiseProduct(f);
      const Eigen::Vector3d h = model_->board_to_pixel * Eigen::Vector3d(b.x(), b.y(), 1.0);
      const cv::Point2d src = Bilinear(u.map_x(), u.map_y(), h.x() / h.z(), h.y() / h.z());
      const Eigen::Vector2d z = *truth_->PixelOfBoard(b, 1.0);
      sum2 += (Eigen::Vector2d(src.x, src.y) - z).squaredNorm();
      ++n;
    }
  }
  const double rms = std::sqrt(sum2 / n);
  std::printf("camera frame: map at H*b against the true pixel of b: %.4f px RMS over %d points\n",
              rms, n);
  EXPECT_LE(rms, 0.06);
  EXPECT_GT(u.outside_domain(), 0);  // the frame beyond the board is not calibrated, and says so
}

TEST_F(Undistort, InterpolatedMapsEqualPerPixelEvaluation) {
  const Undistorter u(*model_, WithFloatMaps());
  cv::Mat dx, dy;
  CameraMapsDirect(*model_, model_->levels.back(), &dx, &dy);
  double worst = 0;
  for (int v = 0; v < dx.rows; ++v) {
    for (int i = 0; i < dx.cols; ++i) {
      if (!u.inside().at<uchar>(v, i)) continue;
      worst = std::max<double>(worst, std::hypot(u.map_x().at<float>(v, i) - dx.at<float>(v, i),
                                                 u.map_y().at<float>(v, i) - dy.at<float>(v, i)));
    }
  }
  std::printf("grid-interpolated against per-pixel maps: worst %.2e px\n", worst);
  EXPECT_LE(worst, 1e-3);  // float storage of ~1000 px
}

TEST_F(Undistort, PlaneModeIsAnOrthophotoAtTheStatedScale) {
  UndistortOptions o;
  o.geometry = Geometry::kPlane;
  o.plane_scale = 4000;  // px per metre
  const Undistorter u(*model_, o);
  double sum2 = 0;
  int n = 0;
  for (int v = 0; v < u.output_size().height; v += 17) {
    for (int i = 0; i < u.output_size().width; i += 17) {
      const Eigen::Vector2d b(model_->board_min.x() + i / 4000.0,
                              model_->board_max.y() - v / 4000.0);
      const Eigen::Vector2d z = *truth_->PixelOfBoard(b, 1.0);
      sum2 +=
          (Eigen::Vector2d(u.map_x().at<float>(v, i), u.map_y().at<float>(v, i)) - z).squaredNorm();
      ++n;
    }
  }
  const double rms = std::sqrt(sum2 / n);
  std::printf("orthophoto %dx%d: map against the truth %.4f px RMS\n", u.output_size().width,
              u.output_size().height, rms);
  EXPECT_LE(rms, 0.06);
  EXPECT_EQ(u.outside_domain(), 0);
}

// A flat at a level between the calibrated ones: vignetting (42 % at the corners) and gamma 2.2
// removed, the output is that level everywhere.
TEST_F(Undistort, PhotometricCorrectionFlattensAFlatToItsLevel) {
  const cv::Mat flat =
      cv::imread((*dir_ / "flats" / "flat_0.55.png").string(), cv::IMREAD_UNCHANGED);
  ASSERT_FALSE(flat.empty());
  UndistortOptions o;
  o.geometry = Geometry::kNone;
  o.photometric = true;
  const Undistorter u(*model_, o);
  ApplyReport report;
  const cv::Mat level = u.Apply(flat, &report);
  ASSERT_EQ(level.type(), CV_32FC1);
  // Means over the four quadrants of the calibrated area.
  double sum[4] = {0, 0, 0, 0};
  int count[4] = {0, 0, 0, 0};
  double raw[4] = {0, 0, 0, 0};
  for (int v = 0; v < level.rows; ++v) {
    for (int i = 0; i < level.cols; ++i) {
      if (!u.inside().at<uchar>(v, i)) continue;
      const int q = (v < level.rows / 2 ? 0 : 2) + (i < level.cols / 2 ? 0 : 1);
      sum[q] += level.at<float>(v, i);
      raw[q] += flat.at<uchar>(v, i);
      ++count[q];
    }
  }
  // The domain is where the board is: no pixel of the mask sees a point off the corners' box.
  int strays = 0;
  for (int v = 0; v < level.rows; v += 7) {
    for (int i = 0; i < level.cols; i += 7) {
      if (!u.inside().at<uchar>(v, i)) continue;
      const auto b = truth_->BoardOfPixel(Eigen::Vector2d(i, v), 0.55);
      strays += !b || !model_->InBoardDomain(b->x(), b->y(), 0.01);
    }
  }
  EXPECT_EQ(strays, 0);
  double lo = 1e9, hi = -1e9, raw_lo = 1e9, raw_hi = -1e9;
  for (int q = 0; q < 4; ++q) {
    ASSERT_GT(count[q], 100);
    const double mean = sum[q] / count[q];
    lo = std::min(lo, mean), hi = std::max(hi, mean);
    raw_lo = std::min(raw_lo, raw[q] / count[q]), raw_hi = std::max(raw_hi, raw[q] / count[q]);
    EXPECT_NEAR(mean, 0.55, 0.55 * 0.005) << "quadrant " << q;
  }
  std::printf(
      "flat at 0.55: quadrant means %.4f..%.4f (raw %.1f..%.1f DN); %d pixels outside the range\n",
      lo, hi, raw_lo, raw_hi, report.outside_intensity);
}

TEST_F(Undistort, ABadRequestIsRefusedWithTheReason) {
  UndistortOptions o;
  o.level = 7.0;
  EXPECT_THROW(Undistorter(*model_, o), InputError);
  const Undistorter u(*model_, {});
  EXPECT_THROW(u.Apply(cv::Mat(10, 10, CV_8UC1, cv::Scalar(0))), InputError);
  model::PlaneModel single = *model_;
  single.inverse.resize(2);  // no level inverse
  UndistortOptions p;
  p.photometric = true;
  EXPECT_THROW(Undistorter(single, p), InputError);
}

TEST_F(Undistort, ColourAnd16BitImagesAreAccepted) {
  const Undistorter u(*model_, {});
  const cv::Mat colour(model_->height, model_->width, CV_8UC3, cv::Scalar(10, 100, 200));
  const cv::Mat out = u.Apply(colour);
  EXPECT_EQ(out.type(), CV_8UC3);
  const cv::Mat deep(model_->height, model_->width, CV_16UC1, cv::Scalar(40000));
  EXPECT_EQ(u.Apply(deep).type(), CV_16UC1);
  // Inside the domain the uniform value survives the resampling.
  const cv::Point centre(model_->width / 2, model_->height / 2);
  ASSERT_TRUE(u.inside().at<uchar>(centre));
  EXPECT_EQ(out.at<cv::Vec3b>(centre), cv::Vec3b(10, 100, 200));
}

}  // namespace
}  // namespace orthocal::correct
