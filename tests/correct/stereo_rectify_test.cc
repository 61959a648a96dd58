// A simulated stereo pair (tests/support/rig_scene.h) calibrated from noisy corners and rectified
// with orthocal's own models, checked on the simulator's noise-free corners: their rectified
// images in the two cameras on one row (the target: 0.05 px RMS), and their disparity
// f·B / depth at the truth's depth.

#include "orthocal/correct/stereo_rectify.h"

#include <cmath>
#include <cstdio>
#include <map>
#include <tuple>
#include <vector>

#include <gtest/gtest.h>

#include "orthocal/camera/rig_calibration.h"
#include "orthocal/core/error.h"
#include "orthocal/sim/ground_truth.h"
#include "support/rig_scene.h"
#include "support/truth_detections.h"

namespace orthocal::correct {
namespace {

TEST(StereoRectify, TheTruthsCornersLieOnOneRowAtTheirDisparity) {
  const sim::Scene first = RigReference(30, 11);
  const sim::Scene second = RigSecond(first, RigTruth());
  const model::RigModel rig =
      camera::RigModelOf(camera::CalibrateRig({{"cam0", TruthDetections(first, 0.1, 3)},
                                               {"cam1", TruthDetections(second, 0.1, 4)}}),
                         "truth");
  const PairRectification r = RectifyPair(rig, 0, 1);
  // Its rotations are rotations, and the pair's baseline runs along the rectified x axis.
  for (const Eigen::Matrix3d& m : {r.rect_from_a, r.rect_from_b}) {
    EXPECT_LT((m * m.transpose() - Eigen::Matrix3d::Identity()).norm(), 1e-12);
    EXPECT_NEAR(m.determinant(), 1.0, 1e-12);
  }
  // The noise-free corners, matched by moment, tag and corner.
  const detect::ManifestDetection a = TruthDetections(first), b = TruthDetections(second);
  std::map<std::tuple<std::string, int, int>, Eigen::Vector2d> in_b;
  for (const detect::CaptureDetection& c : b.captures) {
    for (const detect::DetectedCorner& k : c.detection.corners)
      in_b[{c.pose, k.tag_id, k.corner}] = Eigen::Vector2d(k.pixel_x, k.pixel_y);
  }
  std::vector<Eigen::Vector2d> pa, pb;
  double worst_disparity = 0;
  int checked = 0;
  for (const detect::CaptureDetection& c : a.captures) {
    const sim::CameraTruth truth(sim::SceneForView(first, std::stoi(c.pose)));
    for (const detect::DetectedCorner& k : c.detection.corners) {
      const auto it = in_b.find({c.pose, k.tag_id, k.corner});
      if (it == in_b.end()) continue;
      const Eigen::Vector2d left(k.pixel_x, k.pixel_y);
      pa.push_back(left);
      pb.push_back(it->second);
      // The disparity at the truth's depth (the rectified frame's z of the corner).
      const auto ra = r.Rectified(rig, 0, left), rb = r.Rectified(rig, 1, it->second);
      if (!ra || !rb) continue;
      const Eigen::Vector3d p =
          r.rect_from_a *
          (truth.rotation() * Eigen::Vector3d(k.board_x, k.board_y, 0) + truth.translation());
      const double expected = r.k(0, 0) * r.baseline / p.z();
      worst_disparity =
          std::max(worst_disparity, std::abs((ra->x() - rb->x()) - expected) / expected);
      ++checked;
    }
  }
  const EpipolarCheck check = CheckEpipolar(rig, r, pa, pb);
  std::printf(
      "%d true corners in both cameras (%d more outside a covered frame): rectified vertical "
      "disparity %.4f px RMS (%.4f max, mean "
      "%+.4f); disparity within %.3f %% of f·B / depth\n",
      check.points, check.uncovered, check.rms, check.max, check.mean, 100 * worst_disparity);
  EXPECT_GT(check.points, 2000);
  EXPECT_EQ(checked, check.points + check.uncovered);
  EXPECT_LT(check.rms, 0.05);        // the target
  EXPECT_LT(worst_disparity, 0.01);  // the lenses' focal lengths, as calibrated
}

TEST(StereoRectify, RefusesAPairThatIsNone) {
  model::RigModel rig;
  rig.cameras.resize(2);
  rig.cameras[0].id = "a", rig.cameras[1].id = "b";
  EXPECT_THROW(RectifyPair(rig, 0, 0), InputError);
  EXPECT_THROW(RectifyPair(rig, 0, 2), InputError);
  EXPECT_THROW(RectifyPair(rig, 0, 1), InputError);  // both at one place
}

}  // namespace
}  // namespace orthocal::correct
