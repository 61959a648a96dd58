#include "orthocal/camera/rig_calibration.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <map>
#include <set>
#include <tuple>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <ceres/ceres.h>
#include <ceres/rotation.h>

#include "affine_subspace.h"
#include "camera_refit.h"
#include "crosscheck/solver_options.h"
#include "joint_crosscheck.h"
#include "lens_problem.h"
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
// (absent for the reference camera), the moment's pose M and P_c's two coefficient vectors (in
// `shape`'s monomials and scaling).
class RigCost final : public ceres::CostFunction {
 public:
  RigCost(model::CoreProjection core, const PolynomialMap& shape, const ViewCorners& view,
          bool reference)
      : core_(core), shape_(shape), view_(view), reference_(reference) {
    set_num_residuals(2 * view.size());
    const int m = shape.exponents().size();
    if (!reference) mutable_parameter_block_sizes()->push_back(6);
    for (const int size : {6, m, m}) mutable_parameter_block_sizes()->push_back(size);
  }
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override {
    const int n = view_.size(), m = shape_.exponents().size();
    const int first = reference_ ? 0 : 1;  // the moment's block
    const Lens lens{core_, &shape_.exponents(), &shape_.scaling(), parameters[first + 1],
                    parameters[first + 2]};
    double composed[6], dpose[72];
    const double* pose = parameters[first];
    if (!reference_) {
      Compose(parameters[0], parameters[1], composed, jacobians ? dpose : nullptr);
      pose = composed;
    }
    if (!jacobians) {
      ViewResiduals(lens, view_, pose, residuals, nullptr, nullptr);
      return AllFinite(residuals, num_residuals());
    }
    std::vector<double> j(static_cast<size_t>(2 * n) * 6), monomials(static_cast<size_t>(n) * m);
    ViewResiduals(lens, view_, pose, residuals, j.data(), monomials.data());
    const Eigen::Map<const RowMajor> jp(j.data(), 2 * n, 6);
    if (reference_) {
      if (jacobians[0]) Eigen::Map<RowMajor>(jacobians[0], 2 * n, 6) = jp;
    } else {
      const Eigen::Map<const Eigen::Matrix<double, 6, 12, Eigen::RowMajor>> d(dpose);
      for (int block = 0; block < 2; ++block) {
        if (jacobians[block])
          Eigen::Map<RowMajor>(jacobians[block], 2 * n, 6) = jp * d.middleCols<6>(6 * block);
      }
    }
    for (int axis = 0; axis < 2; ++axis) {
      double* jac = jacobians[first + 1 + axis];
      if (jac) CoefficientJacobian(monomials, n, m, axis, jac);
    }
    return AllFinite(residuals, num_residuals());
  }

 private:
  model::CoreProjection core_;
  const PolynomialMap& shape_;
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

// Each camera's used corners per view id: its calibration's views (ViewsOf), less the views and
// the corners that calibration excluded.
std::map<std::string, ViewCorners> UsedCorners(const detect::ManifestDetection& d,
                                               const model::CameraModel& m) {
  std::set<std::string> used;
  for (const model::CameraView& v : m.views) {
    if (!v.excluded) used.insert(v.id);
  }
  std::set<std::tuple<std::string, int, int>> outliers;
  for (const model::Outlier& o : m.outliers) outliers.insert({o.image, o.tag_id, o.corner});
  std::map<std::string, ViewCorners> out;
  for (BoardView& v : ViewsOf(d)) {
    if (!used.count(v.id)) continue;
    for (Observation& o : v.obs)
      o.used = !outliers.count({d.captures[static_cast<size_t>(o.capture)].image, o.tag, o.corner});
    out[v.id] = v.Used();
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

model::RigModel RigModelOf(const RigCalibration& rig, const std::string& manifest) {
  model::RigModel out;
  out.manifest = manifest;
  out.source = manifest;
  out.reference = rig.reference;
  for (const RigCamera& c : rig.cameras) {
    model::RigModel::Camera m;
    m.id = c.id;
    m.model = c.calibration.model;
    m.camera_from_reference = c.camera_from_reference;
    m.covariance = c.covariance;
    m.moments_shared = c.moments_shared;
    m.corners = c.corners;
    m.rms = c.rms;
    m.alone_rms = c.alone_rms;
    out.cameras.push_back(std::move(m));
  }
  out.moments = rig.moments;
  out.reference_from_board = rig.reference_from_board;
  out.rms = rig.rms;
  out.sigma = rig.sigma;
  out.iterations = rig.iterations;
  out.notes = rig.notes;
  return out;
}

double RotationDifferenceDeg(const model::ViewPose& a, const model::ViewPose& b) {
  const Eigen::Matrix3d d = a.RotationMatrix() * b.RotationMatrix().transpose();
  return Eigen::AngleAxisd(d).angle() * 180.0 / M_PI;
}

namespace {

// The parameters of the joint problem in one buffer (Ceres orders parameter blocks by address, in
// the solver's elimination groups and in the covariance, so separate allocations would make the
// order of operations, and the last bits of the results, depend on where the heap put them): the
// moments' poses, eliminated first; then every camera's extrinsics (6 each, the reference's
// unused); then each camera's P, pixel_x's coefficients then pixel_y's.
struct JointParameters {
  std::vector<double> values;
  size_t extrinsics = 0;          // where the extrinsics start
  std::vector<size_t> lens;       // where camera c's coefficients start
  std::vector<size_t> lens_size;  // and how many they are (both components')
  double* moment(size_t m) { return &values[6 * m]; }
  double* extrinsic(int c) { return &values[extrinsics + 6 * static_cast<size_t>(c)]; }
};

// P(0, 0, level) of a lens in `shape`'s monomials with the coefficients at `a` (pixel_x's, then
// pixel_y's): where its axis meets the image.
Eigen::Vector2d AxisPixel(const PolynomialMap& shape, const double* a, double level) {
  const Eigen::Index m = shape.coefficients().rows();
  Eigen::MatrixXd c(m, 2);
  for (int k = 0; k < 2; ++k) c.col(k) = Eigen::Map<const Eigen::VectorXd>(a + k * m, m);
  return PolynomialMap(shape.exponents(), shape.scaling(), c)
      .Evaluate(Eigen::Vector3d(0, 0, level));
}

// Stage 4: the extrinsics' covariance at the joint solution, the lenses' and the moments'
// uncertainty included, scaled by σ̂²: the extrinsics' block of (JᵀJ)⁺ over every parameter
// (each lens in its manifold's tangent space). A high-degree lens has combinations of raw
// monomials its corners barely determine; the pseudo-inverse leaves out eigen-directions below
// 1e-14 of the largest (as Ceres's DENSE_SVD covariance with null_space_rank −1 does), as they do
// not reach the extrinsics. JᵀJ is formed from the sparse Jacobian and decomposed once; Ceres's
// dense SVD of the whole problem took three times the refinement itself.
void ExtrinsicsCovariance(ceres::Problem* problem, JointParameters* x, int reference,
                          RigCalibration* rig) {
  const int cameras = static_cast<int>(rig->cameras.size());
  ceres::Problem::EvaluateOptions options;
  options.apply_loss_function = false;
  options.num_threads = 1;
  for (size_t m = 0; m < x->extrinsics / 6; ++m) options.parameter_blocks.push_back(x->moment(m));
  std::vector<int> extrinsic_column(static_cast<size_t>(cameras), -1);
  int columns = static_cast<int>(x->extrinsics);
  for (int c = 0; c < cameras; ++c) {
    if (c == reference || !problem->HasParameterBlock(x->extrinsic(c))) continue;
    options.parameter_blocks.push_back(x->extrinsic(c));
    extrinsic_column[static_cast<size_t>(c)] = columns;
    columns += 6;
  }
  for (int c = 0; c < cameras; ++c) {
    for (int k = 0; k < 2; ++k) {
      double* block = &x->values[x->lens[static_cast<size_t>(c)]] +
                      k * (x->lens_size[static_cast<size_t>(c)] / 2);
      options.parameter_blocks.push_back(block);
      columns += problem->ParameterBlockTangentSize(block);
    }
  }
  ceres::CRSMatrix jacobian;
  problem->Evaluate(options, nullptr, nullptr, nullptr, &jacobian);
  Eigen::MatrixXd jtj = Eigen::MatrixXd::Zero(columns, columns);
  for (int r = 0; r < jacobian.num_rows; ++r) {
    const int begin = jacobian.rows[static_cast<size_t>(r)];
    const int end = jacobian.rows[static_cast<size_t>(r) + 1];
    for (int i = begin; i < end; ++i) {
      const double v = jacobian.values[static_cast<size_t>(i)];
      const int ci = jacobian.cols[static_cast<size_t>(i)];
      for (int j = begin; j < end; ++j)
        jtj(ci, jacobian.cols[static_cast<size_t>(j)]) +=
            v * jacobian.values[static_cast<size_t>(j)];
    }
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eigen(jtj);
  if (eigen.info() != Eigen::Success || !(eigen.eigenvalues().maxCoeff() > 0)) {
    rig->notes.push_back(
        "the extrinsics' covariance could not be computed (a rank-deficient problem: too few "
        "shared moments?)");
    return;
  }
  const double floor = 1e-14 * eigen.eigenvalues().maxCoeff();
  Eigen::VectorXd inverse = Eigen::VectorXd::Zero(columns);
  for (int i = 0; i < columns; ++i) {
    if (eigen.eigenvalues()[i] > floor) inverse[i] = 1.0 / eigen.eigenvalues()[i];
  }
  for (int c = 0; c < cameras; ++c) {
    const int at = extrinsic_column[static_cast<size_t>(c)];
    if (at < 0) continue;
    const Eigen::MatrixXd v = eigen.eigenvectors().middleRows(at, 6);
    rig->cameras[static_cast<size_t>(c)].covariance =
        v * inverse.asDiagonal() * v.transpose() * (rig->sigma * rig->sigma);
  }
}

// Stages 3 and 4: every camera's lens, the extrinsics and the moments' poses refined at once on
// every camera's corners, each lens keeping its gauge and radial rows (an affine-subspace
// manifold), and the extrinsics' covariance at the solution.
void RefineJointly(const std::vector<RigCameraInput>& inputs, int reference,
                   const std::map<std::string, int>& moment_index,
                   std::vector<std::array<double, 6>>* moment_params,
                   std::vector<Eigen::Vector2d>* principal_points, RigCalibration* rig) {
  const int cameras = static_cast<int>(inputs.size());
  std::vector<PolynomialMap> shapes;
  std::vector<std::map<std::string, ViewCorners>> corners;
  JointParameters x;
  for (const auto& p : *moment_params) x.values.insert(x.values.end(), p.begin(), p.end());
  x.extrinsics = x.values.size();
  x.values.resize(x.extrinsics + 6 * static_cast<size_t>(cameras), 0.0);
  for (int c = 0; c < cameras; ++c)
    PoseArray(rig->cameras[c].camera_from_reference, x.extrinsic(c));
  std::vector<std::vector<Eigen::MatrixXd>> gauges;
  for (int c = 0; c < cameras; ++c) {
    const CameraCalibration& cal = rig->cameras[static_cast<size_t>(c)].calibration;
    shapes.push_back(LensMapOf(cal.model));
    corners.push_back(UsedCorners(inputs[static_cast<size_t>(c)].detections, cal.model));
    Gauge gauge;
    gauge.principal_point = cal.model.principal_point;
    gauge.level = cal.model.gauge_level;
    LensShape shape;
    shape.core = cal.model.core;
    shape.degree = cal.degree, shape.radial = cal.radial, shape.level_degree = cal.level_degree;
    // Radial terms single out the lens's axis: there the principal point moves with the poses (as
    // in the coupled step of one camera's alternation), and only the roll stays pinned.
    gauges.push_back(GaugeRows(shapes.back(), shape, gauge, shape.radial <= shape.degree));
    x.lens.push_back(x.values.size());
    x.lens_size.push_back(2 * static_cast<size_t>(shapes.back().coefficients().rows()));
    const Eigen::MatrixXd& a = shapes.back().coefficients();
    for (int k = 0; k < 2; ++k)
      x.values.insert(x.values.end(), a.col(k).data(), a.col(k).data() + a.rows());
  }
  ceres::Problem::Options problem_options;
  problem_options.cost_function_ownership = ceres::TAKE_OWNERSHIP;
  problem_options.manifold_ownership = ceres::TAKE_OWNERSHIP;
  ceres::Problem problem(problem_options);
  auto* ordering = new ceres::ParameterBlockOrdering;
  int residuals = 0, parameters = 0;
  struct Block {
    int camera;
    const std::string* moment;
    int corners;
    ceres::ResidualBlockId id;
  };
  std::vector<Block> blocks;
  for (int c = 0; c < cameras; ++c) {
    const bool is_reference = c == reference;
    const int m = shapes[static_cast<size_t>(c)].exponents().size();
    double* ax = &x.values[x.lens[static_cast<size_t>(c)]];
    double* ay = ax + m;
    for (const auto& [id, view] : corners[static_cast<size_t>(c)]) {
      if (view.size() == 0) continue;
      double* moment = x.moment(static_cast<size_t>(moment_index.at(id)));
      auto* cost = new RigCost(rig->cameras[c].calibration.model.core,
                               shapes[static_cast<size_t>(c)], view, is_reference);
      const ceres::ResidualBlockId b =
          is_reference ? problem.AddResidualBlock(cost, nullptr, moment, ax, ay)
                       : problem.AddResidualBlock(cost, nullptr, x.extrinsic(c), moment, ax, ay);
      blocks.push_back({c, &id, view.size(), b});
      residuals += 2 * view.size();
      rig->cameras[static_cast<size_t>(c)].corners += view.size();
      ordering->AddElementToGroup(moment, 0);
      if (!is_reference) ordering->AddElementToGroup(x.extrinsic(c), 1);
    }
    problem.SetManifold(ax, new AffineSubspace(gauges[static_cast<size_t>(c)][0]));
    problem.SetManifold(ay, new AffineSubspace(gauges[static_cast<size_t>(c)][1]));
    ordering->AddElementToGroup(ax, 1);
    ordering->AddElementToGroup(ay, 1);
    parameters += 2 * m - static_cast<int>(gauges[static_cast<size_t>(c)][0].rows() +
                                           gauges[static_cast<size_t>(c)][1].rows());
    if (!is_reference) parameters += 6;
  }
  parameters += static_cast<int>(x.extrinsics);  // the moments' 6 each
  ceres::Solver::Options solver = QuietSolverOptions(ceres::DENSE_SCHUR, 200, 1e-16, 1e-14);
  solver.linear_solver_ordering.reset(ordering);
  ceres::Solver::Summary summary;
  ceres::Solve(solver, &problem, &summary);
  rig->iterations = static_cast<int>(summary.iterations.size());
  if (!summary.IsSolutionUsable())
    throw NumericalFailure("the rig's joint refinement failed: " + summary.message);
  std::vector<double> sum2(static_cast<size_t>(cameras), 0.0);
  double total2 = 0;
  for (const Block& b : blocks) {
    double cost = 0;
    problem.EvaluateResidualBlock(b.id, false, &cost, nullptr, nullptr);
    sum2[static_cast<size_t>(b.camera)] += 2 * cost;
    total2 += 2 * cost;
    rig->fits.push_back({*b.moment, b.camera, b.corners, std::sqrt(2 * cost / b.corners)});
  }
  rig->rms = std::sqrt(total2 / std::max(1, residuals / 2));
  rig->sigma = std::sqrt(total2 / std::max(1, residuals - parameters));
  for (int c = 0; c < cameras; ++c) {
    RigCamera& cam = rig->cameras[static_cast<size_t>(c)];
    cam.rms = cam.corners ? std::sqrt(sum2[static_cast<size_t>(c)] / cam.corners) : 0.0;
    cam.camera_from_reference = c == reference ? model::ViewPose{} : PoseOf(x.extrinsic(c));
  }
  for (size_t i = 0; i < moment_params->size(); ++i)
    rig->reference_from_board.push_back(PoseOf(x.moment(i)));
  // Each lens where the joint solution put its axis: P(0, 0, gauge level).
  for (int c = 0; c < cameras; ++c) {
    principal_points->push_back(AxisPixel(shapes[static_cast<size_t>(c)],
                                          &x.values[x.lens[static_cast<size_t>(c)]],
                                          rig->cameras[c].calibration.model.gauge_level));
  }
  ExtrinsicsCovariance(&problem, &x, reference, rig);
}

// Each moment's corners in the rig against the same view in its camera's own calibration (before
// stage 5 replaces it): a moment whose joint RMS is above 3 × its own and beyond it by 5 times the
// moments' median joint RMS (one bad moment pulls the others too) was not seen by the cameras at
// one board pose.
void CheckMoments(RigCalibration* rig) {
  std::set<std::string> flagged;
  std::vector<double> all;
  for (const RigMomentFit& f : rig->fits) all.push_back(f.rms);
  std::nth_element(all.begin(), all.begin() + all.size() / 2, all.end());
  const double typical = all.empty() ? 0.0 : all[all.size() / 2];
  for (RigMomentFit& f : rig->fits) {
    const model::CameraModel& alone = rig->cameras[static_cast<size_t>(f.camera)].calibration.model;
    for (const model::CameraView& v : alone.views) {
      if (v.id == f.moment) f.alone_rms = v.rms;
    }
    if (f.rms > 3 * f.alone_rms && f.rms > f.alone_rms + 5 * typical && !flagged.count(f.moment)) {
      flagged.insert(f.moment);
      rig->inconsistent_moments.push_back(f.moment);
      char buf[512];
      std::snprintf(
          buf, sizeof buf,
          "moment %s: camera %s's corners are %.3f px RMS in the rig against %.3f px "
          "alone; were the cameras not taken together (their synchronisation), or did "
          "the board move between the exposures? Left out of the rig but for the reference camera",
          f.moment.c_str(), rig->cameras[static_cast<size_t>(f.camera)].id.c_str(), f.rms,
          f.alone_rms);
      rig->notes.push_back(buf);
    }
  }
}

}  // namespace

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
  // 3. and 4.
  std::vector<Eigen::Vector2d> principal_points;
  RefineJointly(inputs, options.reference, moment_index, &moment_params, &principal_points, &rig);
  CheckMoments(&rig);
  if (!rig.inconsistent_moments.empty() && options.leave_out_inconsistent_moments) {
    // Once more without them (but in the reference camera, whose lens they still serve).
    std::vector<RigCameraInput> kept = inputs;
    const std::set<std::string> drop(rig.inconsistent_moments.begin(),
                                     rig.inconsistent_moments.end());
    for (int c = 0; c < cameras; ++c) {
      if (c == options.reference) continue;
      kept[static_cast<size_t>(c)].detections =
          detect::WithoutPoses(inputs[static_cast<size_t>(c)].detections, drop);
    }
    RigCalibrationOptions again = options;
    again.leave_out_inconsistent_moments = false;
    say("rig: " + std::to_string(drop.size()) + " moments left out, the rig again");
    RigCalibration out = CalibrateRig(kept, again, progress);
    out.notes.insert(out.notes.begin(), rig.notes.begin(), rig.notes.end());
    out.inconsistent_moments.insert(out.inconsistent_moments.begin(),
                                    rig.inconsistent_moments.begin(),
                                    rig.inconsistent_moments.end());
    return out;
  }
  // 5. Each camera's model at the joint solution: its views at the rig's poses of their moments.
  for (int c = 0; c < cameras; ++c) {
    RigCamera& cam = rig.cameras[static_cast<size_t>(c)];
    std::map<std::string, model::ViewPose> at;
    for (const auto& [id, pose] : poses[static_cast<size_t>(c)]) {
      const model::ViewPose& m = rig.reference_from_board[static_cast<size_t>(moment_index.at(id))];
      at[id] = c == options.reference ? m : Then(cam.camera_from_reference, m);
    }
    say("camera " + cam.id + ": its model at the rig's solution");
    cam.alone_rms = cam.calibration.model.summary.rms;
    cam.alone_view_cv_rms = cam.calibration.model.summary.view_cv_rms;
    cam.calibration =
        RefitAtPoses(inputs[static_cast<size_t>(c)].detections, cam.calibration, at,
                     principal_points[static_cast<size_t>(c)],
                     [&](const std::string& s) { say("camera " + cam.id + ": " + s); });
  }
  say("rig: " + std::to_string(cameras) + " cameras, " + std::to_string(rig.moments.size()) +
      " moments, joint refinement " + std::to_string(rig.iterations) + " iterations, RMS " +
      std::to_string(rig.rms) + " px");
  return rig;
}

}  // namespace orthocal::camera
