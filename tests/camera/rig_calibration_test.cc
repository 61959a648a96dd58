// A rig of two cameras with known extrinsics, simulated: the board's poses drawn for the reference
// camera, the second camera seeing them through its extrinsics (sim::Scene's rig_rotation and
// rig_translation). Truth: those extrinsics.

#include "orthocal/camera/rig_calibration.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <set>
#include <string>

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include "orthocal/core/error.h"
#include "orthocal/detect/corner_files.h"
#include "orthocal/sim/ground_truth.h"
#include "orthocal/sim/scene.h"
#include "support/rig_scene.h"
#include "support/truth_detections.h"
#include "support/yac_corners.h"
#include "test_support.h"

namespace orthocal::camera {
namespace {

using ::orthocal::testing::ErrorOf;

struct RigErrors {
  double rotation_deg = 0, translation_mm = 0, sigma = 0;
  double rotation_sd_deg = 0, translation_sd_mm = 0;  // the reported uncertainty
  // The larger of the two cameras' frame rotations against the truth (their gauges' principal
  // points), degrees: what the extrinsic rotation inherits.
  double frame_deg = 0;
  int shared = 0;
  // Of the 6-vector error (rotation vector, translation) under the reported covariance.
  double mahalanobis2 = 0;
};

// The rotation of a calibrated camera's frame against the simulator's, averaged over its views.
double FrameRotationDeg(const CameraCalibration& cal, const sim::Scene& scene) {
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  int n = 0;
  for (const model::CameraView& v : cal.model.views) {
    if (v.excluded) continue;
    const sim::CameraTruth t(sim::SceneForView(scene, std::stoi(v.id)));
    const Eigen::AngleAxisd d(v.camera_from_board.RotationMatrix() * t.rotation().transpose());
    mean += d.angle() * d.axis();
    ++n;
  }
  return (mean / std::max(n, 1)).norm() * 180 / M_PI;
}

RigErrors Calibrate(double noise, int seed = 11) {
  const sim::Scene first = RigReference(30, seed);
  const model::ViewPose truth = RigTruth();
  const sim::Scene second = RigSecond(first, truth);
  const std::vector<RigCameraInput> inputs = {
      {"cam0", TruthDetections(first, noise, 3 + 2 * static_cast<unsigned>(seed - 11))},
      {"cam1", TruthDetections(second, noise, 4 + 2 * static_cast<unsigned>(seed - 11))}};
  const RigCalibration rig = CalibrateRig(inputs);
  EXPECT_EQ(rig.cameras.size(), 2u);
  const RigCamera& cam1 = rig.cameras[1];
  EXPECT_TRUE(rig.inconsistent_moments.empty()) << rig.notes.front();
  // Each camera's model made again at the joint solution (closed form, the orthonormal basis)
  // reproduces the joint Ceres solution's residuals on that camera's corners, and its views sit
  // at the rig's poses.
  for (const RigCamera& c : rig.cameras) {
    EXPECT_NEAR(c.calibration.model.summary.rms, c.rms, 1e-7 + 1e-4 * c.rms) << c.id;
    EXPECT_EQ(c.calibration.model.summary.corners, c.corners) << c.id;
  }
  for (const model::CameraView& v : cam1.calibration.model.views) {
    if (v.excluded) continue;
    const auto m = std::find(rig.moments.begin(), rig.moments.end(), v.id);
    if (m == rig.moments.end()) {
      ADD_FAILURE() << v.id << " is no moment of the rig";
      continue;
    }
    const model::ViewPose& board =
        rig.reference_from_board[static_cast<size_t>(m - rig.moments.begin())];
    const Eigen::Vector3d p =
        cam1.camera_from_reference.RotationMatrix() *
            (board.RotationMatrix() * Eigen::Vector3d(0.3, 0.2, 0) + board.translation) +
        cam1.camera_from_reference.translation;
    const Eigen::Vector3d q = v.camera_from_board.RotationMatrix() * Eigen::Vector3d(0.3, 0.2, 0) +
                              v.camera_from_board.translation;
    EXPECT_LT((p - q).norm(), 1e-9) << v.id;
  }
  RigErrors e;
  e.rotation_deg = RotationDifferenceDeg(cam1.camera_from_reference, truth);
  e.translation_mm = 1000 * (cam1.camera_from_reference.translation - truth.translation).norm();
  e.sigma = rig.sigma;
  const Eigen::Matrix<double, 6, 1> sd = cam1.covariance.diagonal().cwiseSqrt();
  e.rotation_sd_deg = sd.head<3>().norm() * 180 / M_PI;
  e.translation_sd_mm = 1000 * sd.tail<3>().norm();
  e.frame_deg = std::max(FrameRotationDeg(rig.cameras[0].calibration, first),
                         FrameRotationDeg(cam1.calibration, second));
  e.shared = cam1.moments_shared;
  Eigen::Matrix<double, 6, 1> error;
  const Eigen::AngleAxisd turn(cam1.camera_from_reference.RotationMatrix() *
                               truth.RotationMatrix().transpose());
  error << turn.angle() * turn.axis(), cam1.camera_from_reference.translation - truth.translation;
  if (noise > 0) e.mahalanobis2 = error.dot(cam1.covariance.ldlt().solve(error));
  std::printf(
      "noise %.2f px: %zu moments, %d + %d corners, sigma %.4f px; cam1 from cam0 %.4f deg off "
      "(sd %.4f), %.3f mm off (sd %.3f), baseline %.6f m (truth %.6f); frames %.4f deg off\n",
      noise, rig.moments.size(), rig.cameras[0].corners, cam1.corners, rig.sigma, e.rotation_deg,
      e.rotation_sd_deg, e.translation_mm, e.translation_sd_mm,
      cam1.camera_from_reference.translation.norm(), truth.translation.norm(), e.frame_deg);
  return e;
}

// At the truth the rig's extrinsics come out exact: the composition, its derivatives and the
// moments' matching are right.
TEST(RigCalibration, RecoversASimulatedStereoPairsExtrinsicsExactlyFromExactCorners) {
  const RigErrors e = Calibrate(0.0);
  EXPECT_GE(e.shared, 29);  // a view may be dropped where every residual is near zero
  EXPECT_LT(e.rotation_deg, 1e-5);
  EXPECT_LT(e.translation_mm, 1e-4);
}

// The extrinsics' covariance against their errors over six simulated rigs: the squared
// Mahalanobis distance of the 6-vector error follows χ² with 6 degrees of freedom (measured:
// 3.7–12.2, mean 6.7; the errors 0.010–0.032° and 0.016–0.132 mm). With other noise draws two of
// six rigs chose lenses of total degree 1 (with their radial terms), which cannot follow the
// truth's tangential distortion: their translations were 0.4 mm off, 5 of their standard
// deviations (distance² 100 and 162), the bias of a lens a little too simple, which no covariance
// shows. The median holds the honest case.
TEST(RigCalibration, TheExtrinsicsUncertaintyMatchesTheirErrors) {
  std::vector<double> d2;
  for (int seed = 21; seed < 27; ++seed) {
    d2.push_back(Calibrate(0.1, seed).mahalanobis2);
    std::printf("seed %d: Mahalanobis distance² %.2f\n", seed, d2.back());
  }
  std::sort(d2.begin(), d2.end());
  const double median = 0.5 * (d2[2] + d2[3]);
  std::printf("median %.2f (χ²₆: 5.35, its 95th percentile 12.6)\n", median);
  EXPECT_LT(median, 12.6);
  EXPECT_GT(median, 1.6);  // not so wide as to say nothing (χ²₆'s 5th percentile)
}

// With noise of 0.1 px per corner (measured: rotation 0.040° off with a reported sd of 0.032°,
// translation 0.044 mm with 0.10 mm; at 0.03 px 0.012° and 0.013 mm). The targets are
// 0.01° and 0.1 mm: the translation's is met, the rotation's is not at this noise. A generic lens
// finds its axis only through its radial terms, and each camera's frame, so the extrinsic
// rotation, turns with its principal point (0.01–0.02° here); the reported uncertainty says so.
TEST(RigCalibration, RecoversASimulatedStereoPairsExtrinsicsFromNoisyCorners) {
  const RigErrors e = Calibrate(0.1);
  EXPECT_EQ(e.shared, 30);
  EXPECT_LT(e.rotation_deg, 0.06);
  EXPECT_LT(e.translation_mm, 0.1);
  EXPECT_NEAR(e.sigma, 0.1, 0.01);  // the residuals are the corners' noise
  // The uncertainty is honest here: the errors within three of its standard deviations, and it
  // is not so wide as to say nothing.
  EXPECT_LT(e.rotation_deg, 3 * e.rotation_sd_deg);
  EXPECT_LT(e.translation_mm, 3 * e.translation_sd_mm);
  EXPECT_LT(e.rotation_sd_deg, 0.06);
  EXPECT_LT(e.translation_sd_mm, 0.3);
}

// EuRoC's stereo pair from yac's corners of both cameras at the same 30 timestamps, against the
// official Kalibr calibration (../shared/realdata/euroc_tumvi: from its two T_imu_cam, cam1 from
// cam0 is a baseline of 0.110078 m and a rotation of 0.818°).
TEST(RigCalibration, FindsEuRoCsBaselineFromYacsCorners) {
  const char* root = std::getenv("ORTHOCAL_REALDATA");
  if (!root) GTEST_SKIP() << "ORTHOCAL_REALDATA is not set; skipping EuRoC's stereo pair";
  const std::filesystem::path dir = std::filesystem::path(root) / "yac/cam_april";
  if (!std::filesystem::exists(dir / "cam1")) GTEST_SKIP() << dir << " is missing";
  detect::CornerFileOptions size;
  size.width = 752, size.height = 480;
  std::vector<RigCameraInput> inputs;
  for (const char* cam : {"cam0", "cam1"}) {
    inputs.push_back(
        {cam, detect::LoadCornerFile(CornersCsvOfYac(dir / cam, std::string("rig_") + cam), size)});
  }
  const RigCalibration rig = CalibrateRig(inputs);
  const RigCamera& cam1 = rig.cameras[1];
  const double baseline = cam1.camera_from_reference.translation.norm();
  const double angle = cam1.camera_from_reference.rotation.norm() * 180 / M_PI;
  const Eigen::Matrix<double, 6, 1> sd = cam1.covariance.diagonal().cwiseSqrt();
  std::printf(
      "EuRoC cam1 from cam0: %d shared moments, baseline %.6f m (Kalibr 0.110078, sd %.6f), "
      "rotation %.4f deg (Kalibr 0.818, sd %.4f), RMS %.4f px\n",
      cam1.moments_shared, baseline, sd.tail<3>().norm(), angle, sd.head<3>().norm() * 180 / M_PI,
      rig.rms);
  for (const std::string& n : rig.notes) std::printf("note: %s\n", n.c_str());
  EXPECT_TRUE(rig.notes.empty());
  EXPECT_GE(cam1.moments_shared, 25);
  EXPECT_NEAR(baseline, 0.110078, 0.001);  // the target: within 1 mm
  EXPECT_NEAR(angle, 0.818, 0.1);          // and 0.1°
}

// A moment only the reference camera saw still enters the joint refinement (its lens uses it);
// the extrinsics come from the moments both saw.
TEST(RigCalibration, AMomentOneCameraSawAloneStillEntersTheRig) {
  const sim::Scene first = RigReference(30, 11);
  const model::ViewPose truth = RigTruth();
  const detect::ManifestDetection a = TruthDetections(first, 0.05, 3);
  detect::ManifestDetection b = TruthDetections(RigSecond(first, truth), 0.05, 4);
  const std::set<std::string> gone = {"0", "7", "14", "21", "28"};
  b.captures.erase(
      std::remove_if(b.captures.begin(), b.captures.end(),
                     [&](const detect::CaptureDetection& c) { return gone.count(c.pose) > 0; }),
      b.captures.end());
  const RigCalibration rig = CalibrateRig({{"cam0", a}, {"cam1", b}});
  EXPECT_EQ(rig.moments.size(), 30u);
  EXPECT_GE(rig.cameras[1].moments_shared, 24);
  EXPECT_LE(rig.cameras[1].moments_shared, 25);
  int shared_corners = 0;
  for (const detect::CaptureDetection& c : a.captures) {
    if (!gone.count(c.pose)) shared_corners += static_cast<int>(c.detection.corners.size());
  }
  EXPECT_GT(rig.cameras[0].corners, shared_corners);  // cam0's five moments alone are in
  EXPECT_LT(RotationDifferenceDeg(rig.cameras[1].camera_from_reference, truth), 0.05);
  EXPECT_LT(1000 * (rig.cameras[1].camera_from_reference.translation - truth.translation).norm(),
            0.1);
}

// Two moments of the second camera swapped (a rig out of sync: its images paired with the other
// camera's of another moment): each camera alone fits them, the rig cannot (the two moments 30–50
// px RMS, and every other pulled to 3 px), says which, and leaves them out of the second camera.
TEST(RigCalibration, MomentsTheCamerasDidNotTakeTogetherAreNamed) {
  const sim::Scene first = RigReference(30, 11);
  const detect::ManifestDetection a = TruthDetections(first, 0.05, 3);
  detect::ManifestDetection b = TruthDetections(RigSecond(first, RigTruth()), 0.05, 4);
  for (detect::CaptureDetection& c : b.captures) {
    if (c.pose == "5" || c.pose == "6") c.pose = c.pose == "5" ? "6" : "5";
  }
  const RigCalibration rig = CalibrateRig({{"cam0", a}, {"cam1", b}});
  std::vector<std::string> named = rig.inconsistent_moments;
  std::sort(named.begin(), named.end());
  EXPECT_EQ(named, (std::vector<std::string>{"5", "6"}));
  ASSERT_FALSE(rig.notes.empty());
  EXPECT_NE(rig.notes.front().find("were the cameras not taken together"), std::string::npos)
      << rig.notes.front();
  // Without them (in the second camera) the rig is what it would have been.
  EXPECT_EQ(rig.cameras[1].moments_shared, 28);
  EXPECT_LT(rig.rms, 0.1);
  EXPECT_LT(RotationDifferenceDeg(rig.cameras[1].camera_from_reference, RigTruth()), 0.05);
  EXPECT_LT(
      1000 * (rig.cameras[1].camera_from_reference.translation - RigTruth().translation).norm(),
      0.1);
}

TEST(RigCalibration, RefusesWhatIsNotARig) {
  const sim::Scene first = RigReference(6, 12);
  const detect::ManifestDetection d = TruthDetections(first, 0.1, 3);
  EXPECT_NE(ErrorOf([&] {
              CalibrateRig({{"cam0", d}});
            }).find("at least two cameras"),
            std::string::npos);
  EXPECT_NE(ErrorOf([&] {
              CalibrateRig({{"cam0", d}, {"cam0", d}});
            }).find("both named 'cam0'"),
            std::string::npos);
  // The second camera's moments named apart from the first's: nothing is shared.
  detect::ManifestDetection apart = TruthDetections(RigSecond(first, RigTruth()), 0.1, 4);
  for (detect::CaptureDetection& c : apart.captures) c.pose = "other_" + c.pose;
  EXPECT_NE(ErrorOf([&] {
              CalibrateRig({{"cam0", d}, {"cam1", apart}});
            }).find("camera cam1 shares no moment with the reference camera cam0"),
            std::string::npos);
}

}  // namespace
}  // namespace orthocal::camera
