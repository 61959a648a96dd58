// The camera calibration's stages, each alone on simulated corners (src/camera's private
// headers): the start, the alternation, the shape search and its cross-validation, the outliers,
// the inverse, the uncertainty and the joint cross-check. camera_calibration_test.cc tests the
// whole pipeline against the simulator's truth.

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <set>
#include <string>
#include <vector>

#include <Eigen/Eigenvalues>
#include <gtest/gtest.h>

#include "alternation.h"
#include "camera_start.h"
#include "joint_crosscheck.h"
#include "lens_inverse.h"
#include "lens_outliers.h"
#include "lens_problem.h"
#include "lens_uncertainty.h"
#include "orthocal/core/error.h"
#include "orthocal/core/model_selection.h"
#include "orthocal/sim/scene.h"
#include "shape_search.h"
#include "support/brown_scene.h"
#include "support/truth_detections.h"

namespace orthocal::camera {
namespace {

constexpr double kNoise = 0.03;  // px per component on every corner
const Progress kQuiet = [](const std::string&) {};

// 16 views of the wide Brown–Conrady lens (800 × 600, k1 −0.28) with 0.03 px of noise, started
// by orthocal's radial start and converged once at a fixed shape: the state each stage after the
// start takes.
class CameraStages : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    scene_ = new sim::Scene(sim::ParseScene(BrownSceneJson(16, 31), "brown", "."));
    detections_ = new detect::ManifestDetection(TruthDetections(*scene_, kNoise, 7));
    options_ = new CameraCalibrationOptions;
    options_->core = model::CoreProjection::kPinhole;
    options_->degree = 6;
    options_->radial_degree = 6;
    options_->level_degree = 0;
    estimate_ = new LensEstimate;
    estimate_->views = ViewsOf(*detections_);
    const std::vector<int> usable =
        ScreenViews(&estimate_->views, detections_->manifest, &estimate_->notes);
    start_ =
        new CameraStart(StartCamera(&estimate_->views, usable, 800, 600, {1.0}, *options_, kQuiet));
    estimate_->gauge = start_->gauge;
    estimate_->shape = start_->shape;
    Converge(estimate_, *options_, kQuiet);
  }
  static void TearDownTestSuite() {
    delete estimate_;
    delete start_;
    delete options_;
    delete detections_;
    delete scene_;
  }

  static sim::Scene* scene_;
  static detect::ManifestDetection* detections_;
  static CameraCalibrationOptions* options_;
  static CameraStart* start_;
  static LensEstimate* estimate_;
};

sim::Scene* CameraStages::scene_ = nullptr;
detect::ManifestDetection* CameraStages::detections_ = nullptr;
CameraCalibrationOptions* CameraStages::options_ = nullptr;
CameraStart* CameraStages::start_ = nullptr;
LensEstimate* CameraStages::estimate_ = nullptr;

// The RMS a correct model leaves: σ per component, √2 σ Euclidean, less the parameters' share
// (P's 2 × 28 terms and 6 per view, of 2 per corner).
double ExpectedRms(const LensEstimate& e) {
  const double n = UsedPoints(e.views);
  const double dof = 2 * n - 2.0 * LensTerms(e.shape) - 6.0 * UsedViews(e.views);
  return std::sqrt(2.0) * kNoise * std::sqrt(dof / (2 * n));
}

TEST_F(CameraStages, ScreeningExcludesViewsThatCannotGiveAPose) {
  std::vector<BoardView> views = ViewsOf(*detections_);
  views[0].obs.resize(5);                                 // too few corners
  for (Observation& o : views[1].obs) o.board.y() = 0.0;  // all on one line
  std::vector<std::string> notes;
  const std::vector<int> usable = ScreenViews(&views, "m", &notes);
  EXPECT_TRUE(views[0].excluded);
  EXPECT_TRUE(views[1].excluded);
  EXPECT_EQ(usable.size(), views.size() - 2);
  ASSERT_EQ(notes.size(), 2u);
  EXPECT_NE(notes[0].find("5 corners (a pose needs 6)"), std::string::npos) << notes[0];
  EXPECT_NE(notes[1].find("all on one line"), std::string::npos) << notes[1];
  views[2].obs[0].board.z() = 0.01;
  EXPECT_THROW(ScreenViews(&views, "m", &notes), InputError);
}

TEST_F(CameraStages, StartFindsThePrincipalPointAndPosesInFront) {
  // orthocal's radial start on thinned corners (a radial model, no decentring): within a pixel
  // of the truth's centre. OpenCV's rational model, still a choice, gets there too.
  EXPECT_NEAR(start_->gauge.principal_point.x(), scene_->camera.cx, 1.0);
  EXPECT_NEAR(start_->gauge.principal_point.y(), scene_->camera.cy, 1.0);
  EXPECT_EQ(start_->initialisation, "orthocal-radial");
  std::vector<BoardView> views = ViewsOf(*detections_);
  std::vector<std::string> notes;
  CameraCalibrationOptions o = *options_;
  o.initialisation = Initialisation::kRational;
  const CameraStart opencv =
      StartCamera(&views, ScreenViews(&views, "m", &notes), 800, 600, {1.0}, o, kQuiet);
  EXPECT_EQ(opencv.initialisation, "opencv-rational-8");
  EXPECT_NEAR(opencv.gauge.principal_point.x(), scene_->camera.cx, 3.0);
  EXPECT_NEAR(opencv.gauge.principal_point.y(), scene_->camera.cy, 3.0);
  for (const model::ViewPose& p : start_->poses) EXPECT_GT(p.translation.z(), 0.1);
  // The scene's boards are 0.22–0.4 m away.
  for (const model::ViewPose& p : start_->poses) EXPECT_LT(p.translation.z(), 0.5);
}

TEST_F(CameraStages, ExplicitDegreesBeyondTheCornersAreRefused) {
  std::vector<BoardView> views = ViewsOf(*detections_);
  for (size_t v = 2; v < views.size(); ++v) views[v].obs.clear();  // two views' corners only
  std::vector<std::string> notes;
  const std::vector<int> usable = ScreenViews(&views, "m", &notes);
  ASSERT_EQ(usable.size(), 2u);
  CameraCalibrationOptions o = *options_;
  o.degree = 12;  // 91 terms a component, for under 200 corner observations
  o.radial_degree = 12;
  try {
    StartCamera(&views, usable, 800, 600, {1.0}, o, kQuiet);
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("support at most a quarter as many"), std::string::npos)
        << e.what();
  }
}

TEST_F(CameraStages, AlternationReachesTheNoiseAndKeepsTheGauge) {
  const LensEstimate& e = *estimate_;
  // A pinhole degree 6 follows this lens to far below the noise: the RMS is the noise's.
  EXPECT_NEAR(e.fit.rms, ExpectedRms(e), 0.1 * ExpectedRms(e));
  // The gauge: P(0, 0, level) = the principal point, ∂pixel_y/∂u1 = 0 there.
  const PolynomialMap& p = e.fit.fit.map;
  const Eigen::VectorXd at0 = p.Evaluate(Eigen::Vector3d(0, 0, e.gauge.level));
  EXPECT_NEAR(at0[0], e.gauge.principal_point.x(), 1e-9);
  EXPECT_NEAR(at0[1], e.gauge.principal_point.y(), 1e-9);
  const double h = 1e-6;
  const double dy = (p.Evaluate(Eigen::Vector3d(h, 0, e.gauge.level))[1] -
                     p.Evaluate(Eigen::Vector3d(-h, 0, e.gauge.level))[1]) /
                    (2 * h);
  EXPECT_NEAR(dy, 0.0, 1e-4);  // px per unit u, against a focal length of ~380
  // Converged: the history ends flat.
  ASSERT_GE(e.history.size(), 2u);
  EXPECT_LT(std::abs(e.history[e.history.size() - 2] - e.history.back()), 1e-5);
}

TEST_F(CameraStages, CoupledStepNeverRaisesTheRms) {
  LensEstimate e = *estimate_;
  // From poses a little off the converged ones, each step lowers the RMS or changes nothing.
  for (BoardView& v : e.views) v.pose.translation.x() += 2e-4;
  e.fit = FitLens(e.views, e.shape, e.gauge, 0, false);
  for (int step = 0; step < 4; ++step) {
    const double before = e.fit.rms;
    const std::vector<BoardView> views_before = e.views;
    const bool taken = CoupledStep(&e.views, &e.fit, &e.gauge, 0);
    if (taken) {
      EXPECT_LT(e.fit.rms, before);
    } else {
      EXPECT_EQ(e.fit.rms, before);
      EXPECT_EQ(e.views[0].pose.translation, views_before[0].pose.translation);
    }
  }
  EXPECT_NEAR(e.fit.rms, estimate_->fit.rms, 1e-3);
}

// Cross-validation by view by brute force: each view left out of P (refitted on the others at
// their poses), its pose refitted by Ceres on one half of its corners and scored on the other.
double BruteForceViewCv(const LensEstimate& e) {
  double sum2 = 0;
  int count = 0;
  for (size_t v = 0; v < e.views.size(); ++v) {
    if (e.views[v].excluded) continue;
    std::vector<BoardView> others = e.views;
    others[v].excluded = true;
    const LensFit without = FitLens(others, e.shape, e.gauge, 0, false);
    const Lens lens = without.lens();
    const BoardView& held = e.views[v];
    std::vector<int> keys;
    for (const Observation& o : held.obs) keys.push_back(o.key);
    std::sort(keys.begin(), keys.end());
    keys.erase(std::unique(keys.begin(), keys.end()), keys.end());
    for (int fit_half = 0; fit_half < 2; ++fit_half) {
      ViewCorners fit_corners, score_corners;
      for (const Observation& o : held.obs) {
        const int half =
            static_cast<int>(std::lower_bound(keys.begin(), keys.end(), o.key) - keys.begin()) % 2;
        ViewCorners& c = half == fit_half ? fit_corners : score_corners;
        c.board.push_back(o.board);
        c.level.push_back(o.level);
        c.pixel.push_back(o.pixel);
      }
      const model::ViewPose pose = SolvePose(lens, fit_corners, held.pose);
      double p[6];
      PoseArray(pose, p);
      std::vector<double> r(2 * static_cast<size_t>(score_corners.size()));
      ViewResiduals(lens, score_corners, p, r.data(), nullptr, nullptr);
      for (double x : r) sum2 += x * x;
      count += score_corners.size();
    }
  }
  return std::sqrt(sum2 / count);
}

TEST_F(CameraStages, ClosedFormViewCrossValidationMatchesBruteForce) {
  const LensEstimate& e = *estimate_;
  const LensFit with_values = FitLens(e.views, e.shape, e.gauge, 0, true);
  const double closed = ViewCrossValidation(e.views, with_values, 0);
  const double brute = BruteForceViewCv(e);
  // The closed form leaves each view out of P exactly and refits its pose to first order; the
  // pose moves by a fraction of a pixel's worth, so the two agree to well under a percent.
  EXPECT_NEAR(closed, brute, 0.01 * brute) << "closed form " << closed << ", brute force " << brute;
  // Held out is worse than fitted, and within a few times the noise.
  EXPECT_GT(closed, e.fit.rms);
  EXPECT_LT(closed, 3 * ExpectedRms(e));
}

TEST_F(CameraStages, ShapeSearchChoosesTheFewestTermsWithinTheTolerance) {
  const LensEstimate& e = *estimate_;
  CameraCalibrationOptions o;
  o.core = model::CoreProjection::kPinhole;
  o.level_degree = 0;
  o.max_degree = 8;
  std::vector<CameraDegreeTrial> trials;
  const LensShape choice = ShapeSearch(e.views, e.gauge, o, 0, &trials).Full(e.shape);
  ASSERT_FALSE(trials.empty());
  double best = std::numeric_limits<double>::infinity();
  for (const CameraDegreeTrial& t : trials) best = std::min(best, t.cv_rms);
  // The rule, by brute force over the trials: no trial within the tolerance has fewer terms.
  const CameraDegreeTrial* chosen = nullptr;
  for (const CameraDegreeTrial& t : trials) {
    if (t.degree == choice.degree && t.radial == choice.radial) chosen = &t;
  }
  ASSERT_NE(chosen, nullptr);
  EXPECT_LE(chosen->cv_rms, kLensShapeTolerance * best);
  for (const CameraDegreeTrial& t : trials) {
    if (t.cv_rms <= kLensShapeTolerance * best) {
      EXPECT_GE(t.terms, chosen->terms);
    }
  }
  // This lens needs more than a cubic: k1 −0.28 bends the corners by tens of pixels.
  EXPECT_GE(choice.degree + (choice.radial > choice.degree ? 2 : 0), 4);
}

TEST_F(CameraStages, OutliersAreTheDisplacedCornersAndNoOthers) {
  LensEstimate e = *estimate_;
  // Three corners of three views moved by 0.5 px (17 σ): the studentised test finds them. (A
  // pixel or more would lift their views' RMS beyond 3× the median's, and the views would go.)
  const std::vector<std::pair<int, int>> moved = {{2, 5}, {7, 11}, {12, 20}};
  for (const auto& [v, k] : moved) e.views[v].obs[k].pixel.x() += 0.5;
  e.fit = FitLens(e.views, e.shape, e.gauge, 0, true);
  std::vector<model::Outlier> outliers;
  std::vector<std::string> notes;
  const int found = MarkOutliers(&e.views, *detections_, e.fit, *options_, &outliers, &notes);
  EXPECT_EQ(found, 3);
  for (const auto& [v, k] : moved) EXPECT_FALSE(e.views[v].obs[k].used) << v << " " << k;
  EXPECT_EQ(UsedPoints(e.views), UsedPoints(estimate_->views) - 3);
  for (const model::Outlier& o : outliers) EXPECT_EQ(o.component, "pixel_x");
  EXPECT_TRUE(notes.empty());  // no view was excluded
}

TEST_F(CameraStages, TooManyOutliersAtOnceAreTakenBack) {
  LensEstimate e = *estimate_;
  CameraCalibrationOptions o = *options_;
  o.outlier_sigma = 0.5;  // a third of every corner is beyond it: the model, not the corners
  const bool any = ExcludeOutliers(&e, 3, *detections_, o, kQuiet);
  EXPECT_FALSE(any);
  EXPECT_EQ(UsedPoints(e.views), UsedPoints(estimate_->views));
  EXPECT_TRUE(e.outliers.empty());
  ASSERT_EQ(e.notes.size(), estimate_->notes.size() + 1);
  EXPECT_NE(e.notes.back().find("too many to be outliers"), std::string::npos) << e.notes.back();
}

// The alternation's model, as far as evaluating it needs: its forward map, the inverse `q` of
// degree `degree`, and the views' poses and hulls.
model::CameraModel ModelOf(const LensEstimate& e, const ScatteredFit& q, int degree) {
  model::CameraModel m;
  m.width = 800;
  m.height = 600;
  m.core = e.shape.core;
  m.levels = {1.0};
  m.gauge_level = 1.0;
  m.principal_point = e.gauge.principal_point;
  m.forward = ForwardComponents(e.fit.fit.map, e.shape);
  m.inverse = {
      Component(q.map, 0, "u1", "1", {"pixel_x", "pixel_y", "level"}, {degree, degree, 0}, degree),
      Component(q.map, 1, "u2", "1", {"pixel_x", "pixel_y", "level"}, {degree, degree, 0}, degree)};
  for (const BoardView& v : e.views) {
    model::CameraView cv;
    cv.id = v.id;
    cv.camera_from_board = v.pose;
    std::vector<Eigen::Vector2d> pixels;
    for (const Observation& o : v.obs) pixels.push_back(o.pixel);
    cv.hull = model::ConvexHull(pixels);
    m.views.push_back(cv);
  }
  return m;
}

TEST_F(CameraStages, InverseStartsNewtonWellEverywhereTheViewsReach) {
  const LensEstimate& e = *estimate_;
  const LensFit with_values = FitLens(e.views, e.shape, e.gauge, 0, true);
  int degree = 0;
  const ScatteredFit q = FitInverse(with_values, 12, &degree);
  EXPECT_GE(degree, 3);
  EXPECT_LE(degree, 12);
  const model::CameraModel m = ModelOf(e, q, degree);
  // At every corner's fitted pixel ŷ: Q alone lands within a few pixels (this barrel lens in
  // the pinhole core has an inverse no global polynomial follows closely), and Newton from Q
  // makes the round trip exact.
  double q_rms = 0, newton_worst = 0;
  for (Eigen::Index i = 0; i < with_values.x.rows(); ++i) {
    const Eigen::Vector3d u = with_values.x.row(i).transpose();
    const Eigen::VectorXd y = with_values.fit.map.Evaluate(u);
    const Eigen::Vector2d pixel(y[0], y[1]);
    q_rms += (m.Forward(m.InverseApprox(pixel, 1.0), 1.0) - pixel).squaredNorm();
    const auto exact = m.UnprojectToU(pixel, 1.0);
    ASSERT_TRUE(exact) << i;
    newton_worst = std::max(newton_worst, (m.Forward(*exact, 1.0) - pixel).norm());
  }
  q_rms = std::sqrt(q_rms / static_cast<double>(with_values.x.rows()));
  EXPECT_LT(q_rms, 3.0);
  EXPECT_LT(newton_worst, 1e-6);
}

TEST_F(CameraStages, UncertaintyScalesWithTheNoiseAndGrowsBeyondTheViews) {
  const LensEstimate& e = *estimate_;
  const LensFit with_values = FitLens(e.views, e.shape, e.gauge, 0, true);
  const auto one = UncertaintyOf(e.views, with_values, e.gauge, 0, 1.0);
  const auto two = UncertaintyOf(e.views, with_values, e.gauge, 0, 2.0);
  ASSERT_TRUE(one && two);
  // First order in the noise: the covariance goes with σ².
  EXPECT_NEAR((two->covariance - 4 * one->covariance).norm(), 0.0, 1e-9 * two->covariance.norm());
  // Symmetric and positive semi-definite.
  EXPECT_NEAR((one->covariance - one->covariance.transpose()).norm(), 0.0,
              1e-12 * one->covariance.norm());
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(one->covariance);
  EXPECT_GT(eig.eigenvalues().minCoeff(), -1e-9 * eig.eigenvalues().maxCoeff());
  // Near the axis, inside every view's reach, against far out where no corner was.
  // In the gauge's frame the axis is pinned: nothing moves there (the frame's rotation, taken
  // out over the covered frame with the summary, is projection_uncertainty_test.cc's). Inside
  // every view's reach, against far out where no corner was.
  EXPECT_LT(one->InGaugeFrame(Eigen::Vector2d(0, 0), 1.0).trace(),
            1e-9 * one->InGaugeFrame(Eigen::Vector2d(0.3, 0.2), 1.0).trace());
  const double inside = std::sqrt(0.5 * one->InGaugeFrame(Eigen::Vector2d(0.3, 0.2), 1.0).trace());
  const double far = std::sqrt(0.5 * one->InGaugeFrame(Eigen::Vector2d(2.5, 2.5), 1.0).trace());
  EXPECT_GT(inside, 0.0);
  EXPECT_GT(far, 10 * inside);
}

TEST_F(CameraStages, JointRefinementAgreesWithTheAlternation) {
  const LensEstimate& e = *estimate_;
  const LensFit with_values = FitLens(e.views, e.shape, e.gauge, 0, true);
  int degree = 0;
  const model::CameraModel m = ModelOf(e, FitInverse(with_values, 12, &degree), degree);
  const JointCrossCheck joint = CrossCheckJointly(e.views, start_->poses, e.shape, e.gauge, 0, m);
  // Both minimise the same sum of squares under the same gauge from the same start.
  EXPECT_NEAR(joint.model.summary.rms, e.fit.rms, 1e-4);
  EXPECT_LT(joint.rms, 0.01);
  EXPECT_LT(joint.max, 0.05);
  EXPECT_NE(joint.note.find("joint Ceres refinement"), std::string::npos);
}

}  // namespace
}  // namespace orthocal::camera
