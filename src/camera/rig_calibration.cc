#include "orthocal/camera/rig_calibration.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <map>
#include <memory>
#include <set>
#include <tuple>

#include <Eigen/Geometry>
#include <ceres/ceres.h>
#include <ceres/rotation.h>

#include "crosscheck/solver_options.h"
#include "lens_residuals.h"
#include "orthocal/core/error.h"

namespace orthocal::camera {
namespace {

using RowMajor = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
using Jet12 = ceres::Jet<double, 12>;

// camera_from_reference ∘ reference_from_board, as (angle-axis, translation), with its 6 × 12
// Jacobian (row-major) with respect to both poses' parameters when `jacobian` is not null.
void Compose(const double* extrinsic, const double* moment, double* out, double* jacobian) {
  Jet12 e[6], m[6];
  for (int k = 0; k < 6; ++k) {
    e[k] = Jet12(extrinsic[k], k);
    m[k] = Jet12(moment[k], 6 + k);
  }
  Jet12 re[9], rm[9], r[9];
  ceres::AngleAxisToRotationMatrix(e, ceres::ColumnMajorAdapter3x3(re));
  ceres::AngleAxisToRotationMatrix(m, ceres::ColumnMajorAdapter3x3(rm));
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) {
      r[i + 3 * j] = re[i] * rm[3 * j] + re[i + 3] * rm[1 + 3 * j] + re[i + 6] * rm[2 + 3 * j];
    }
  }
  Jet12 c[6];
  ceres::RotationMatrixToAngleAxis(ceres::ColumnMajorAdapter3x3(static_cast<const Jet12*>(r)), c);
  Jet12 t[3];
  ceres::AngleAxisRotatePoint(e, m + 3, t);
  for (int k = 0; k < 3; ++k) c[3 + k] = t[k] + e[3 + k];
  for (int k = 0; k < 6; ++k) {
    out[k] = c[k].a;
    if (jacobian) {
      for (int j = 0; j < 12; ++j) jacobian[k * 12 + j] = c[k].v[j];
    }
  }
}

// One camera's corners at one moment: residuals P_c(core(E (M b))) − pixel over the extrinsics E
// (absent for the reference camera) and the moment's pose M.
class RigCost final : public ceres::CostFunction {
 public:
  RigCost(const Lens& lens, const ViewCorners& view, bool reference)
      : lens_(lens), view_(view), reference_(reference) {
    set_num_residuals(2 * view.size());
    if (!reference) mutable_parameter_block_sizes()->push_back(6);
    mutable_parameter_block_sizes()->push_back(6);
  }
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override {
    const int n = view_.size();
    if (reference_) {
      ViewResiduals(lens_, view_, parameters[0], residuals, jacobians ? jacobians[0] : nullptr,
                    nullptr);
      return AllFinite(residuals);
    }
    double pose[6], dpose[72];
    Compose(parameters[0], parameters[1], pose, jacobians ? dpose : nullptr);
    if (!jacobians) {
      ViewResiduals(lens_, view_, pose, residuals, nullptr, nullptr);
      return AllFinite(residuals);
    }
    std::vector<double> j(static_cast<size_t>(2 * n) * 6);
    ViewResiduals(lens_, view_, pose, residuals, j.data(), nullptr);
    const Eigen::Map<const RowMajor> jp(j.data(), 2 * n, 6);
    const Eigen::Map<const Eigen::Matrix<double, 6, 12, Eigen::RowMajor>> d(dpose);
    for (int block = 0; block < 2; ++block) {
      if (!jacobians[block]) continue;
      Eigen::Map<RowMajor>(jacobians[block], 2 * n, 6) = jp * d.middleCols<6>(6 * block);
    }
    return AllFinite(residuals);
  }

 private:
  bool AllFinite(const double* r) const {
    for (int i = 0; i < num_residuals(); ++i) {
      if (!std::isfinite(r[i])) return false;
    }
    return true;
  }
  const Lens& lens_;
  const ViewCorners& view_;
  bool reference_;
};

model::ViewPose Inverse(const model::ViewPose& p) {
  const Eigen::Matrix3d r = p.RotationMatrix().transpose();
  model::ViewPose out;
  const Eigen::AngleAxisd aa(r);
  out.rotation = aa.angle() * aa.axis();
  out.translation = -(r * p.translation);
  return out;
}

model::ViewPose Then(const model::ViewPose& second, const model::ViewPose& first) {
  double a[6], b[6], c[6];
  PoseArray(second, a);
  PoseArray(first, b);
  Compose(a, b, c, nullptr);
  return PoseOf(c);
}

// Each camera's used corners per view id: the corners of its captures at that pose, less the
// corners its calibration excluded.
std::map<std::string, ViewCorners> UsedCorners(const detect::ManifestDetection& d,
                                               const model::CameraModel& m) {
  std::set<std::string> used;
  for (const model::CameraView& v : m.views) {
    if (!v.excluded) used.insert(v.id);
  }
  std::set<std::tuple<std::string, int, int>> outliers;
  for (const model::Outlier& o : m.outliers) outliers.insert({o.image, o.tag_id, o.corner});
  std::map<std::string, ViewCorners> out;
  for (const detect::CaptureDetection& c : d.captures) {
    if (!used.count(c.pose)) continue;
    ViewCorners& v = out[c.pose];
    for (const detect::DetectedCorner& k : c.detection.corners) {
      if (outliers.count({c.image, k.tag_id, k.corner})) continue;
      v.board.emplace_back(k.board_x, k.board_y, k.board_z);
      v.level.push_back(c.level);
      v.pixel.emplace_back(k.pixel_x, k.pixel_y);
    }
  }
  return out;
}

std::map<std::string, model::ViewPose> UsedPoses(const model::CameraModel& m) {
  std::map<std::string, model::ViewPose> out;
  for (const model::CameraView& v : m.views) {
    if (!v.excluded) out[v.id] = v.camera_from_board;
  }
  return out;
}

// The extrinsics' start: of the per-moment estimates, the one nearest the others (rotation angle
// plus translation over the boards' typical distance).
model::ViewPose StartExtrinsics(const std::map<std::string, model::ViewPose>& reference,
                                const std::map<std::string, model::ViewPose>& camera, int* shared) {
  std::vector<model::ViewPose> candidates;
  std::vector<double> distances;
  for (const auto& [id, ref] : reference) {
    const auto it = camera.find(id);
    if (it == camera.end()) continue;
    candidates.push_back(Then(it->second, Inverse(ref)));
    distances.push_back(ref.translation.norm());
  }
  *shared = static_cast<int>(candidates.size());
  if (candidates.empty()) return {};
  std::nth_element(distances.begin(), distances.begin() + distances.size() / 2, distances.end());
  const double scale = std::max(distances[distances.size() / 2], 1e-9);
  size_t best = 0;
  double best_score = 1e300;
  for (size_t i = 0; i < candidates.size(); ++i) {
    double score = 0;
    for (const model::ViewPose& other : candidates) {
      score += RotationDifferenceDeg(candidates[i], other) * M_PI / 180 +
               (candidates[i].translation - other.translation).norm() / scale;
    }
    if (score < best_score) best_score = score, best = i;
  }
  return candidates[best];
}

}  // namespace

double RotationDifferenceDeg(const model::ViewPose& a, const model::ViewPose& b) {
  const Eigen::Matrix3d d = a.RotationMatrix() * b.RotationMatrix().transpose();
  return Eigen::AngleAxisd(d).angle() * 180.0 / M_PI;
}

RigCalibration CalibrateRig(const std::vector<RigCameraInput>& inputs,
                            const RigCalibrationOptions& options,
                            const std::function<void(const std::string&)>& progress) {
  const auto say = [&](const std::string& s) {
    if (progress) progress(s);
  };
  const int cameras = static_cast<int>(inputs.size());
  if (cameras < 2) throw InputError("a rig needs at least two cameras");
  if (options.reference < 0 || options.reference >= cameras)
    throw InputError("the rig's reference camera must be one of its " + std::to_string(cameras));
  std::set<std::string> ids;
  for (const RigCameraInput& in : inputs) {
    if (!ids.insert(in.id).second)
      throw InputError("two cameras of the rig are both named '" + in.id + "'");
  }
  RigCalibration rig;
  rig.reference = options.reference;
  // 1. Each camera alone.
  for (const RigCameraInput& in : inputs) {
    RigCamera c;
    c.id = in.id;
    try {
      c.calibration = CalibrateCamera(in.detections, options.camera, [&](const std::string& s) {
        say("camera " + in.id + ": " + s);
      });
    } catch (const InputError& e) {
      throw InputError("camera " + in.id + ": " + e.what());
    }
    rig.cameras.push_back(std::move(c));
  }
  // 2. The extrinsics' start, and each moment's pose in the reference frame.
  std::vector<std::map<std::string, model::ViewPose>> poses;
  for (const RigCamera& c : rig.cameras) poses.push_back(UsedPoses(c.calibration.model));
  const auto& reference_poses = poses[static_cast<size_t>(options.reference)];
  for (int c = 0; c < cameras; ++c) {
    RigCamera& cam = rig.cameras[static_cast<size_t>(c)];
    if (c == options.reference) continue;
    cam.camera_from_reference =
        StartExtrinsics(reference_poses, poses[static_cast<size_t>(c)], &cam.moments_shared);
    if (cam.moments_shared == 0) {
      throw InputError("camera " + cam.id + " shares no moment with the reference camera " +
                       rig.cameras[static_cast<size_t>(options.reference)].id +
                       " (moments are matched by their pose ids); give views where both see the "
                       "board");
    }
  }
  rig.cameras[static_cast<size_t>(options.reference)].moments_shared =
      static_cast<int>(reference_poses.size());
  std::map<std::string, int> moment_index;
  std::vector<std::array<double, 6>> moment_params;
  for (int pass = 0; pass < 2; ++pass) {  // the reference's moments first
    for (int c = 0; c < cameras; ++c) {
      if ((c == options.reference) != (pass == 0)) continue;
      for (const auto& [id, pose] : poses[static_cast<size_t>(c)]) {
        if (moment_index.count(id)) continue;
        const model::ViewPose m =
            c == options.reference
                ? pose
                : Then(Inverse(rig.cameras[static_cast<size_t>(c)].camera_from_reference), pose);
        moment_index[id] = static_cast<int>(rig.moments.size());
        rig.moments.push_back(id);
        std::array<double, 6> p;
        PoseArray(m, p.data());
        moment_params.push_back(p);
      }
    }
  }
  // 3. The joint refinement.
  std::vector<std::array<double, 6>> extrinsic_params(static_cast<size_t>(cameras));
  for (int c = 0; c < cameras; ++c)
    PoseArray(rig.cameras[static_cast<size_t>(c)].camera_from_reference,
              extrinsic_params[static_cast<size_t>(c)].data());
  std::vector<std::unique_ptr<PolynomialMap>> maps;
  std::vector<std::unique_ptr<Lens>> lenses;
  std::vector<std::map<std::string, ViewCorners>> corners;
  for (int c = 0; c < cameras; ++c) {
    const model::CameraModel& m = rig.cameras[static_cast<size_t>(c)].calibration.model;
    maps.push_back(std::make_unique<PolynomialMap>(LensMapOf(m)));
    lenses.push_back(std::make_unique<Lens>(Lens::Of(m.core, *maps.back())));
    corners.push_back(UsedCorners(inputs[static_cast<size_t>(c)].detections, m));
  }
  ceres::Problem::Options problem_options;
  problem_options.cost_function_ownership = ceres::TAKE_OWNERSHIP;
  ceres::Problem problem(problem_options);
  auto* ordering = new ceres::ParameterBlockOrdering;
  int residuals = 0;
  std::vector<std::pair<int, ceres::ResidualBlockId>> blocks;  // camera, block
  for (int c = 0; c < cameras; ++c) {
    const bool reference = c == options.reference;
    for (const auto& [id, view] : corners[static_cast<size_t>(c)]) {
      if (view.size() == 0) continue;
      double* moment = moment_params[static_cast<size_t>(moment_index.at(id))].data();
      auto* cost = new RigCost(*lenses[static_cast<size_t>(c)], view, reference);
      const ceres::ResidualBlockId b =
          reference ? problem.AddResidualBlock(cost, nullptr, moment)
                    : problem.AddResidualBlock(
                          cost, nullptr, extrinsic_params[static_cast<size_t>(c)].data(), moment);
      blocks.emplace_back(c, b);
      residuals += 2 * view.size();
      rig.cameras[static_cast<size_t>(c)].corners += view.size();
      ordering->AddElementToGroup(moment, 0);
      if (!reference)
        ordering->AddElementToGroup(extrinsic_params[static_cast<size_t>(c)].data(), 1);
    }
  }
  ceres::Solver::Options solver = QuietSolverOptions(ceres::DENSE_SCHUR, 200, 1e-16, 1e-14);
  solver.linear_solver_ordering.reset(ordering);
  ceres::Solver::Summary summary;
  ceres::Solve(solver, &problem, &summary);
  rig.iterations = static_cast<int>(summary.iterations.size());
  if (!summary.IsSolutionUsable())
    throw NumericalFailure("the rig's joint refinement failed: " + summary.message);
  // Residuals per camera.
  std::vector<double> sum2(static_cast<size_t>(cameras), 0.0);
  double total2 = 0;
  for (const auto& [c, b] : blocks) {
    double cost = 0;
    problem.EvaluateResidualBlock(b, false, &cost, nullptr, nullptr);
    sum2[static_cast<size_t>(c)] += 2 * cost;
    total2 += 2 * cost;
  }
  const int parameters = 6 * static_cast<int>(rig.moments.size()) + 6 * (cameras - 1);
  rig.rms = std::sqrt(total2 / std::max(1, residuals / 2));
  rig.sigma = std::sqrt(total2 / std::max(1, residuals - parameters));
  for (int c = 0; c < cameras; ++c) {
    RigCamera& cam = rig.cameras[static_cast<size_t>(c)];
    cam.rms = cam.corners ? std::sqrt(sum2[static_cast<size_t>(c)] / cam.corners) : 0.0;
    cam.camera_from_reference = c == options.reference
                                    ? model::ViewPose{}
                                    : PoseOf(extrinsic_params[static_cast<size_t>(c)].data());
  }
  for (const auto& p : moment_params) rig.reference_from_board.push_back(PoseOf(p.data()));
  // 4. The extrinsics' covariance.
  ceres::Covariance::Options covariance_options;
  covariance_options.algorithm_type = ceres::DENSE_SVD;
  covariance_options.num_threads = 1;
  ceres::Covariance covariance(covariance_options);
  std::vector<std::pair<const double*, const double*>> wanted;
  for (int c = 0; c < cameras; ++c) {
    if (c == options.reference) continue;
    const double* e = extrinsic_params[static_cast<size_t>(c)].data();
    wanted.emplace_back(e, e);
  }
  if (covariance.Compute(wanted, &problem)) {
    for (int c = 0; c < cameras; ++c) {
      if (c == options.reference) continue;
      double cov[36];
      const double* e = extrinsic_params[static_cast<size_t>(c)].data();
      covariance.GetCovarianceBlock(e, e, cov);
      rig.cameras[static_cast<size_t>(c)].covariance =
          Eigen::Map<Eigen::Matrix<double, 6, 6, Eigen::RowMajor>>(cov) * (rig.sigma * rig.sigma);
    }
  } else {
    rig.notes.push_back(
        "the extrinsics' covariance could not be computed (a rank-deficient "
        "problem: too few shared moments?)");
  }
  say("rig: " + std::to_string(cameras) + " cameras, " + std::to_string(rig.moments.size()) +
      " moments, joint refinement " + std::to_string(rig.iterations) + " iterations, RMS " +
      std::to_string(rig.rms) + " px");
  return rig;
}

}  // namespace orthocal::camera
