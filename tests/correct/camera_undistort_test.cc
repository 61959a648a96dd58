#include "orthocal/correct/camera_undistort.h"

#include <cmath>
#include <string>
#include <vector>

#include <Eigen/Dense>
#include <gtest/gtest.h>
#include <opencv2/calib3d.hpp>

#include "orthocal/camera/camera_calibration.h"
#include "orthocal/sim/scene.h"
#include "support/camera_truth.h"
#include "support/truth_detections.h"
#include "test_support.h"

namespace orthocal::correct {
namespace {

// The set: testdata's wide Brown–Conrady scene, 30 views, corners with 0.03 px noise.
struct WideSet {
  sim::Scene scene;
  model::CameraModel model;
};

const WideSet& Wide() {
  static const WideSet s = [] {
    WideSet w;
    w.scene =
        sim::LoadScene(std::string(ORTHOCAL_SOURCE_DIR) + "/testdata/scenes/wide_brown_30.json");
    w.model = camera::CalibrateCamera(TruthDetections(w.scene, 0.03, 30)).model;
    return w;
  }();
  return s;
}

// How far the undistorted image is from a pinhole image of the true camera: the output pixel w
// of each grid point, against the truth's pinhole point q of the ray its source pixel sees. For
// a pinhole image w = K R q exactly (K the new matrix, R the calibration's small gauge rotation
// from the truth's frame), a homography; any residual from the best homography bends straight
// lines. Returns the RMS in output px over the covered grid points, and their fraction.
std::pair<double, double> StraightnessAgainstTruth(const CameraUndistorter& u,
                                                   const sim::CameraModel& truth, int step) {
  std::vector<cv::Point2d> q, w;
  int grid = 0;
  for (int v = step / 2; v < u.output_size().height; v += step) {
    for (int i = step / 2; i < u.output_size().width; i += step) {
      ++grid;
      if (!u.covered().at<uchar>(v, i)) continue;
      const Eigen::Vector2d source(u.map_x().at<float>(v, i), u.map_y().at<float>(v, i));
      const auto ray = truth.Unproject(source);
      if (!ray) continue;
      q.emplace_back(ray->x() / ray->z(), ray->y() / ray->z());
      w.emplace_back(i, v);
    }
  }
  const cv::Mat h = cv::findHomography(q, w, 0);
  std::vector<cv::Point2d> back;
  cv::perspectiveTransform(q, back, h);
  double sum = 0;
  for (size_t k = 0; k < w.size(); ++k) sum += std::pow(cv::norm(back[k] - w[k]), 2);
  return {std::sqrt(sum / static_cast<double>(w.size())), static_cast<double>(w.size()) / grid};
}

TEST(CameraUndistort, TheWholeFrameComesOutAPinholeImageOfTheTrueCamera) {
  CameraUndistortOptions options;
  options.float_maps = true;
  const CameraUndistorter u(Wide().model, options);
  const auto [rms, fraction] = StraightnessAgainstTruth(u, Wide().scene.camera, 6);
  std::printf("alpha 0: %.4f px RMS from a pinhole image over %.1f %% of the frame\n", rms,
              100 * fraction);
  EXPECT_LT(rms, 0.05);
  EXPECT_GE(fraction, 0.90);
  // At alpha 0 every output pixel sees the frame (bar a rounding at the very corners).
  EXPECT_LT(u.outside_frame(), u.output_size().area() / 10000);
}

TEST(CameraUndistort, AlphaOneKeepsEverySourcePixel) {
  CameraUndistortOptions options;
  options.alpha = 1;
  const CameraUndistorter u(Wide().model, options);
  const model::CameraModel& m = Wide().model;
  const Eigen::Matrix3d& k = u.camera_matrix();
  // Every pixel of the source frame's border lands inside the output (within half a pixel).
  double worst_inside = 1e9;  // the least distance inside the output's edge
  for (int t = 0; t <= 100; ++t) {
    const double a = t / 100.0;
    for (const Eigen::Vector2d& p :
         {Eigen::Vector2d(a * (m.width - 1), 0), Eigen::Vector2d(a * (m.width - 1), m.height - 1),
          Eigen::Vector2d(0, a * (m.height - 1)),
          Eigen::Vector2d(m.width - 1, a * (m.height - 1))}) {
      const auto ray = m.Unproject(p, m.DefaultLevel());
      ASSERT_TRUE(ray);
      const Eigen::Vector3d w = k * (*ray / ray->z());
      worst_inside = std::min(
          {worst_inside, w.x() + 0.5, w.y() + 0.5, m.width - 0.5 - w.x(), m.height - 0.5 - w.y()});
    }
  }
  EXPECT_GT(worst_inside, -1e-6);
  EXPECT_LT(worst_inside, 0.5);  // and the smallest such image: the border touches its edge
  // A wider view than alpha 0's.
  const CameraUndistorter zero(m, {});
  EXPECT_LT(k(0, 0), zero.camera_matrix()(0, 0));
  EXPECT_GT(u.outside_frame(), 0);
}

TEST(CameraUndistort, TheNodeMapsMatchPerPixelEvaluation) {
  CameraUndistortOptions options;
  options.float_maps = true;
  options.alpha = 0.5;
  const CameraUndistorter u(Wide().model, options);
  cv::Mat dx, dy;
  CameraModelMapsDirect(Wide().model, u.camera_matrix(), u.level(), u.output_size(), &dx, &dy);
  double worst = 0;
  for (int v = 0; v < dx.rows; ++v) {
    for (int i = 0; i < dx.cols; ++i) {
      worst = std::max(worst, std::hypot(double{dx.at<float>(v, i) - u.map_x().at<float>(v, i)},
                                         double{dy.at<float>(v, i) - u.map_y().at<float>(v, i)}));
    }
  }
  EXPECT_LT(worst, 1e-3);
}

TEST(CameraUndistort, PixelsBeyondTheViewsAreFlaggedAndOnRequestFilled) {
  // Only the views whose corners stay in the right half of the frame: the left half is
  // extrapolated.
  model::CameraModel m = Wide().model;
  for (model::CameraView& v : m.views) {
    for (const Eigen::Vector2d& p : v.hull) v.excluded = v.excluded || p.x() < 0.5 * m.width;
  }
  CameraUndistortOptions options;
  options.fill = 7;
  const CameraUndistorter keep(m, options);
  EXPECT_EQ(keep.covered().at<uchar>(m.height / 2, 5), 0);
  EXPECT_GT(keep.uncovered(), keep.output_size().area() / 3);
  options.fill_uncovered = true;
  const CameraUndistorter fill(m, options);
  const cv::Mat image(m.height, m.width, CV_8UC1, cv::Scalar(200));
  const cv::Mat kept = keep.Apply(image), filled = fill.Apply(image);
  EXPECT_EQ(kept.at<uchar>(m.height / 2, 5), 200);
  EXPECT_EQ(filled.at<uchar>(m.height / 2, 5), 7);
  EXPECT_EQ(filled.at<uchar>(m.height / 2, m.width - 100), 200);
}

// The rays of the covered frame: unprojection then projection returns to the pixel, and each ray
// lands on its pixel through the true camera, after the best rotation between the frames (the
// calibration's gauge), to 0.02 px.
TEST(CameraModelRays, RaysOfTheCoveredFrameAreTheTruths) {
  const model::CameraModel& m = Wide().model;
  const sim::CameraModel& truth = Wide().scene.camera;
  const model::CoverageIndex coverage = model::CoverageIndex::OfViews(m.views);
  std::vector<Eigen::Vector2d> pixels;
  std::vector<Eigen::Vector3d> rays;
  double round_trip = 0;
  for (int y = 4; y < m.height; y += 8) {
    for (int x = 4; x < m.width; x += 8) {
      const Eigen::Vector2d p(x, y);
      if (!coverage.Inside(p)) continue;
      const auto ray = m.Unproject(p, m.DefaultLevel());
      ASSERT_TRUE(ray) << x << "," << y;
      EXPECT_NEAR(ray->norm(), 1.0, 1e-12);
      round_trip = std::max(round_trip, (*m.Project(*ray, m.DefaultLevel()) - p).norm());
      pixels.push_back(p);
      rays.push_back(*ray);
    }
  }
  EXPECT_LT(round_trip, 0.01);
  const TruthError e = RotationAlignedError(
      pixels, rays, [&](const Eigen::Vector3d& r) { return truth.Project(r); });
  const double rms = e.rms;
  std::printf(
      "%zu covered pixels: round trip %.2e px max; rays against the truth %.4f px RMS (frames %.4f "
      "deg apart)\n",
      pixels.size(), round_trip, rms, e.rotation_deg);
  EXPECT_LT(rms, 0.02);
  EXPECT_GT(pixels.size(), 9000u);
}

TEST(CameraUndistort, BadOptionsAreRefused) {
  CameraUndistortOptions options;
  options.alpha = 1.5;
  EXPECT_NE(testing::ErrorOf([&] { CameraUndistorter u(Wide().model, options); }).find("alpha"),
            std::string::npos);
  options.alpha = 0;
  options.level = 7.0;
  EXPECT_NE(testing::ErrorOf([&] {
              CameraUndistorter u(Wide().model, options);
            }).find("outside the calibrated levels"),
            std::string::npos);
  const CameraUndistorter u(Wide().model, {});
  const cv::Mat small(10, 10, CV_8UC1);
  EXPECT_NE(testing::ErrorOf([&] { u.Apply(small); }).find("the image is 10x10"),
            std::string::npos);
}

}  // namespace
}  // namespace orthocal::correct
