#include "radial_start.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Dense>
#include <ceres/ceres.h>
#include <ceres/rotation.h>

#include "crosscheck/solver_options.h"
#include "orthocal/core/error.h"

namespace orthocal::camera {
namespace {

// Corners per view the start works on: enough for the poses and the radial profile, few enough to
// be quick (the alternation refines everything on all corners).
constexpr int kCornersPerView = 40;
// The refinement's Cauchy scale, px: a corner much further off than this from the radial model
// hardly pulls the start.
constexpr double kCauchyPx = 2.0;
constexpr int kMaxRefinementIterations = 60;
// A start whose radial model is further than this from its corners (RMS, px) has not found the
// lens (a lens that is not radially symmetric, or views it cannot place): OpenCV's is tried.
constexpr double kPoorStartPx = 3.0;
// The refined model's parameters: cx, cy, fx, fy, k1..k4, p1, p2.
constexpr int kIntrinsics = 10;

// One view's distinct board points, evenly thinned, centred and scaled: board = mean + scale·b̃.
struct StartView {
  std::vector<Eigen::Vector2d> board;  // original board coordinates
  std::vector<Eigen::Vector2d> pixel;
  Eigen::Vector2d mean = Eigen::Vector2d::Zero();
  double scale = 1;
  Eigen::Vector2d Tilde(size_t i) const { return (board[i] - mean) / scale; }
};

std::vector<StartView> Thin(const std::vector<ViewCorners>& views) {
  std::vector<StartView> out;
  for (const ViewCorners& v : views) {
    StartView s;
    for (const int i : ThinnedRows(v, kCornersPerView)) {
      s.board.push_back(v.board[static_cast<size_t>(i)].head<2>());
      s.pixel.push_back(v.pixel[static_cast<size_t>(i)]);
    }
    for (const Eigen::Vector2d& b : s.board) s.mean += b / static_cast<double>(s.board.size());
    double spread = 0;
    for (const Eigen::Vector2d& b : s.board) spread += (b - s.mean).squaredNorm();
    s.scale = std::sqrt(spread / static_cast<double>(std::max<size_t>(1, s.board.size())));
    out.push_back(s);
  }
  return out;
}

// A view's pose in its centred board coordinates, p = scale·R b̃ + t, from radial alignment:
// R's two candidates (the sign of r31, r32) and t's x and y; t3 comes later.
struct Alignment {
  std::array<Eigen::Matrix3d, 2> r;
  Eigen::Vector2d t12 = Eigen::Vector2d::Zero();
  int choice = 0;
  double t3 = 0;
  bool ok = false;
};

Alignment AlignRadially(const StartView& v, const Eigen::Vector2d& centre) {
  Alignment out;
  const Eigen::Index n = static_cast<Eigen::Index>(v.pixel.size());
  if (n < 6 || !(v.scale > 0)) return out;
  Eigen::MatrixXd a(n, 6);
  for (Eigen::Index i = 0; i < n; ++i) {
    const Eigen::Vector2d b = v.Tilde(static_cast<size_t>(i));
    Eigen::Vector2d d = v.pixel[static_cast<size_t>(i)] - centre;
    if (d.norm() > 0) d.normalize();  // the direction is what the constraint is about
    a.row(i) << d.y() * b.x(), d.y() * b.y(), d.y(), -d.x() * b.x(), -d.x() * b.y(), -d.x();
  }
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(a, Eigen::ComputeFullV);
  const Eigen::VectorXd s = svd.singularValues();
  if (!(s[4] > 1e-9 * s[0])) return out;  // the board points on a line through the centre
  const Eigen::VectorXd h = svd.matrixV().col(5);
  const Eigen::Vector2d c1(h[0], h[3]), c2(h[1], h[4]);
  const double aa = c1.squaredNorm(), bb = c2.squaredNorm(), ab = c1.dot(c2);
  // r31² − r32² = |c2|² − |c1|², r31 r32 = −c1·c2 (the columns orthogonal, of equal length).
  const double q = 0.5 * (-(bb - aa) + std::sqrt((bb - aa) * (bb - aa) + 4 * ab * ab));
  const double r32 = std::sqrt(std::max(0.0, q));
  const double r31 =
      r32 > 1e-12 * std::sqrt(aa + bb) ? -ab / r32 : std::sqrt(std::max(0.0, aa - bb));
  const double norm = std::sqrt(aa + r31 * r31);
  if (!(norm > 0)) return out;
  Eigen::Vector3d col1(c1.x(), c1.y(), r31), col2(c2.x(), c2.y(), r32);
  col1 /= norm, col2 /= norm;
  Eigen::Vector2d t12 = Eigen::Vector2d(h[2], h[5]) * v.scale / norm;
  // The sign that puts each pixel on its ray's side of the centre.
  double side = 0;
  for (Eigen::Index i = 0; i < n; ++i) {
    const Eigen::Vector2d b = v.Tilde(static_cast<size_t>(i));
    const Eigen::Vector2d xy = v.scale * (col1.head<2>() * b.x() + col2.head<2>() * b.y()) + t12;
    side += xy.dot(v.pixel[static_cast<size_t>(i)] - centre);
  }
  if (side < 0) col1 = -col1, col2 = -col2, t12 = -t12;
  for (int k = 0; k < 2; ++k) {
    Eigen::Matrix3d r;
    r.col(0) = col1;
    r.col(1) = col2;
    if (k == 1) r(2, 0) = -r(2, 0), r(2, 1) = -r(2, 1);
    r.col(2) = r.col(0).cross(r.col(1));
    // Orthonormal to rounding already; the SVD's nearest rotation removes what is left.
    const Eigen::JacobiSVD<Eigen::Matrix3d> polar(r, Eigen::ComputeFullU | Eigen::ComputeFullV);
    out.r[static_cast<size_t>(k)] = polar.matrixU() * polar.matrixV().transpose();
  }
  out.t12 = t12;
  out.ok = true;
  return out;
}

// The radial profile f(ρ) = a0 + a2 ρ² + a3 ρ³ + a4 ρ⁴, ρ in units of `unit` px.
constexpr int kProfileTerms = 4;
double Power(double rho, int term) { return term == 0 ? 1.0 : std::pow(rho, term + 1); }

// One corner's row of the profile's equation f(ρ)·|(x, y)| − ρ t3 = ρ z0 at a candidate.
struct ProfileRow {
  double rho = 0, rho_xy = 0, z0 = 0;
};

ProfileRow RowOf(const StartView& v, const Alignment& al, int k, size_t i,
                 const Eigen::Vector2d& centre, double unit) {
  const Eigen::Vector2d b = v.Tilde(i);
  const Eigen::Matrix3d& r = al.r[static_cast<size_t>(k)];
  const Eigen::Vector3d p = v.scale * (r.col(0) * b.x() + r.col(1) * b.y());
  ProfileRow row;
  row.rho = (v.pixel[i] - centre).norm() / unit;
  row.rho_xy = (p.head<2>() + al.t12).norm();
  row.z0 = p.z();
  return row;
}

// The profile and every view's t3 by least squares, at the views' current choices. Returns the
// profile's coefficients (nullopt when the system is rank-deficient: boards all frontal).
std::optional<Eigen::VectorXd> FitProfile(const std::vector<StartView>& views,
                                          std::vector<Alignment>* al, const Eigen::Vector2d& c,
                                          double unit) {
  std::vector<int> used;
  Eigen::Index rows = 0;
  for (size_t v = 0; v < views.size(); ++v) {
    if ((*al)[v].ok) used.push_back(static_cast<int>(v)), rows += views[v].pixel.size();
  }
  const Eigen::Index cols = kProfileTerms + static_cast<Eigen::Index>(used.size());
  Eigen::MatrixXd a = Eigen::MatrixXd::Zero(rows, cols);
  Eigen::VectorXd rhs(rows);
  Eigen::Index row = 0;
  for (size_t j = 0; j < used.size(); ++j) {
    const size_t v = static_cast<size_t>(used[j]);
    for (size_t i = 0; i < views[v].pixel.size(); ++i, ++row) {
      const ProfileRow p = RowOf(views[v], (*al)[v], (*al)[v].choice, i, c, unit);
      for (int t = 0; t < kProfileTerms; ++t) a(row, t) = Power(p.rho, t) * p.rho_xy;
      a(row, kProfileTerms + static_cast<Eigen::Index>(j)) = -p.rho;
      rhs[row] = p.rho * p.z0;
    }
  }
  const Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(a);
  if (qr.rank() < cols) return std::nullopt;
  const Eigen::VectorXd x = qr.solve(rhs);
  for (size_t j = 0; j < used.size(); ++j)
    (*al)[static_cast<size_t>(used[j])].t3 = x[kProfileTerms + static_cast<Eigen::Index>(j)];
  return Eigen::VectorXd(x.head(kProfileTerms));
}

// Each view's candidate and t3 at a given profile: the candidate whose best t3 fits better.
// Returns how many views changed their choice.
int Choose(const std::vector<StartView>& views, std::vector<Alignment>* al,
           const Eigen::VectorXd& f, const Eigen::Vector2d& c, double unit) {
  int changed = 0;
  for (size_t v = 0; v < views.size(); ++v) {
    Alignment& a = (*al)[v];
    if (!a.ok) continue;
    double best = INFINITY;
    int choice = a.choice;
    double t3 = a.t3;
    for (int k = 0; k < 2; ++k) {
      double num = 0, den = 0;
      std::vector<ProfileRow> rows;
      for (size_t i = 0; i < views[v].pixel.size(); ++i) {
        const ProfileRow p = RowOf(views[v], a, k, i, c, unit);
        double fr = 0;
        for (int t = 0; t < kProfileTerms; ++t) fr += f[t] * Power(p.rho, t);
        num += p.rho * (fr * p.rho_xy - p.rho * p.z0);
        den += p.rho * p.rho;
        rows.push_back(p);
      }
      const double tk = den > 0 ? num / den : 0;
      double cost = 0;
      for (const ProfileRow& p : rows) {
        double fr = 0;
        for (int t = 0; t < kProfileTerms; ++t) fr += f[t] * Power(p.rho, t);
        cost += std::pow(fr * p.rho_xy - p.rho * (p.z0 + tk), 2);
      }
      if (cost < best) best = cost, choice = k, t3 = tk;
    }
    changed += choice != a.choice ? 1 : 0;
    a.choice = choice, a.t3 = t3;
  }
  return changed;
}

// The first choice of each view: the candidate whose own profile (a0, a2 and its t3) puts the
// board in front of the camera (the two candidates' fits are mirror images: f and t3 negated).
void ChooseAlone(const std::vector<StartView>& views, std::vector<Alignment>* al,
                 const Eigen::Vector2d& c, double unit) {
  for (size_t v = 0; v < views.size(); ++v) {
    Alignment& a = (*al)[v];
    if (!a.ok) continue;
    const Eigen::Index n = static_cast<Eigen::Index>(views[v].pixel.size());
    Eigen::MatrixXd m(n, 3);
    Eigen::VectorXd rhs(n);
    for (Eigen::Index i = 0; i < n; ++i) {
      const ProfileRow p = RowOf(views[v], a, 0, static_cast<size_t>(i), c, unit);
      m.row(i) << p.rho_xy, p.rho * p.rho * p.rho_xy, -p.rho;
      rhs[i] = p.rho * p.z0;
    }
    const Eigen::Vector3d x = m.colPivHouseholderQr().solve(rhs);
    a.choice = x[2] >= 0 ? 0 : 1;
  }
}

// The generic radial model's residual for one corner: params = (cx, cy, fx, fy, k1..k4, p1, p2),
// pose =
// (angle-axis, t) on the original board coordinates.
struct RadialResidual {
  Eigen::Vector2d board, pixel;
  bool pinhole = false;  // a = tan θ (a pinhole lens's radius), else a = θ
  template <typename T>
  bool operator()(const T* intrinsics, const T* pose, T* residual) const {
    const T b[3] = {T(board.x()), T(board.y()), T(0)};
    T p[3];
    ceres::AngleAxisRotatePoint(pose, b, p);
    for (int k = 0; k < 3; ++k) p[k] += pose[3 + k];
    // The undistorted point: (x, y)·a/r, a = tan θ or θ; then the radial factor and Brown–
    // Conrady's decentring on it, as OpenCV's models put them.
    const T r2 = p[0] * p[0] + p[1] * p[1];
    T to_a = T(1) / p[2];  // a / r, its limit on the axis
    if (r2 >= T(1e-24)) {
      const T r = sqrt(r2);
      to_a = (pinhole ? r / p[2] : atan2(r, p[2])) / r;
    }
    const T x = to_a * p[0], y = to_a * p[1], a2 = x * x + y * y;
    const T radial = T(1) + a2 * (intrinsics[4] +
                                  a2 * (intrinsics[5] + a2 * (intrinsics[6] + a2 * intrinsics[7])));
    const T p1 = intrinsics[8], p2 = intrinsics[9];
    const T xd = x * radial + T(2) * p1 * x * y + p2 * (a2 + T(2) * x * x);
    const T yd = y * radial + p1 * (a2 + T(2) * y * y) + T(2) * p2 * x * y;
    residual[0] = intrinsics[0] + intrinsics[2] * xd - T(pixel.x());
    residual[1] = intrinsics[1] + intrinsics[3] * yd - T(pixel.y());
    return true;
  }
};

// Beyond this the refined model is the fisheye's, d(θ); within it the pinhole's, d(tan θ).
constexpr double kPinholeModelAngle = 60.0 * M_PI / 180.0;

// The radial model's form (pinhole while every ray is within kPinholeModelAngle at the linear
// poses), and its focal length and k1, k2 by least squares on (a, ρ) of the corners there.
void FitRadialProfile(const std::vector<StartView>& views, const std::vector<Alignment>& al,
                      const Eigen::Vector2d& c, RadialStart* out) {
  std::vector<std::array<double, 2>> samples;  // θ, ρ px
  for (size_t v = 0; v < views.size(); ++v) {
    if (!al[v].ok) continue;
    const Eigen::Matrix3d& r = al[v].r[static_cast<size_t>(al[v].choice)];
    for (size_t i = 0; i < views[v].pixel.size(); ++i) {
      const Eigen::Vector2d b = views[v].Tilde(i);
      const Eigen::Vector3d p = views[v].scale * (r.col(0) * b.x() + r.col(1) * b.y()) +
                                Eigen::Vector3d(al[v].t12.x(), al[v].t12.y(), al[v].t3);
      samples.push_back({std::atan2(p.head<2>().norm(), p.z()), (views[v].pixel[i] - c).norm()});
    }
  }
  double widest = 0;
  for (const auto& sample : samples) widest = std::max(widest, sample[0]);
  out->pinhole = widest < kPinholeModelAngle;
  Eigen::MatrixXd m(static_cast<Eigen::Index>(samples.size()), 3);
  Eigen::VectorXd rhs(m.rows());
  for (Eigen::Index i = 0; i < m.rows(); ++i) {
    const double theta = samples[static_cast<size_t>(i)][0];
    const double t = out->pinhole ? std::tan(theta) : theta;
    m.row(i) << t, t * t * t, std::pow(t, 5);
    rhs[i] = samples[static_cast<size_t>(i)][1];
  }
  const Eigen::Vector3d x = m.colPivHouseholderQr().solve(rhs);
  out->fx = out->fy = x[0];
  out->k[0] = x[1] / x[0];
  out->k[1] = x[2] / x[0];
}

}  // namespace

RadialStart StartFromRadialModel(const std::vector<ViewCorners>& corners, int width, int height) {
  const std::vector<StartView> views = Thin(corners);
  const Eigen::Vector2d centre(0.5 * (width - 1), 0.5 * (height - 1));
  const double unit = 0.5 * std::hypot(width, height);
  std::vector<Alignment> al;
  int aligned = 0;
  for (const StartView& v : views) {
    al.push_back(AlignRadially(v, centre));
    aligned += al.back().ok ? 1 : 0;
  }
  if (aligned < 2) {
    throw InputError(std::to_string(aligned) + " of " + std::to_string(views.size()) +
                     " views give a pose by radial alignment (6 corners or more, not on a line "
                     "through the image centre); a camera calibration needs at least 2");
  }
  ChooseAlone(views, &al, centre, unit);
  std::optional<Eigen::VectorXd> f;
  for (int round = 0; round < 6; ++round) {
    f = FitProfile(views, &al, centre, unit);
    if (!f) {
      throw InputError(
          "the views do not determine the lens's radial profile (the boards are all seen nearly "
          "frontally, or too few); tilt the board by 20 degrees or more in several views");
    }
    if ((*f)[0] < 0) {  // the mirror image of the whole solution: every board behind the camera
      for (Alignment& a : al) a.choice = 1 - a.choice;
      continue;
    }
    if (Choose(views, &al, *f, centre, unit) == 0) break;
  }
  RadialStart out;
  FitRadialProfile(views, al, centre, &out);
  out.centre = centre;
  // Everything at once: the intrinsics first, then the poses, in one buffer (Ceres orders blocks
  // by address; one allocation keeps the order, and the last bits, the same from run to run).
  std::vector<double> params(kIntrinsics + 6 * views.size(), 0.0);
  params[0] = centre.x(), params[1] = centre.y(), params[2] = out.fx, params[3] = out.fy;
  params[4] = out.k[0], params[5] = out.k[1];
  ceres::Problem problem;
  for (size_t v = 0; v < views.size(); ++v) {
    if (!al[v].ok) continue;
    // p = scale·R b̃ + t' = R (b − mean) + t'  ⇒  t = t' − R·mean.
    const Eigen::Matrix3d& r = al[v].r[static_cast<size_t>(al[v].choice)];
    const Eigen::Vector3d t = Eigen::Vector3d(al[v].t12.x(), al[v].t12.y(), al[v].t3) -
                              r * Eigen::Vector3d(views[v].mean.x(), views[v].mean.y(), 0);
    double* pose = &params[kIntrinsics + 6 * v];
    ceres::RotationMatrixToAngleAxis(ceres::ColumnMajorAdapter3x3(r.data()), pose);
    for (int k = 0; k < 3; ++k) pose[3 + k] = t[k];
    for (size_t i = 0; i < views[v].pixel.size(); ++i) {
      problem.AddResidualBlock(
          new ceres::AutoDiffCostFunction<RadialResidual, 2, kIntrinsics, 6>(
              new RadialResidual{views[v].board[i], views[v].pixel[i], out.pinhole}),
          new ceres::CauchyLoss(kCauchyPx), params.data(), pose);
    }
  }
  ceres::Solver::Options options =
      QuietSolverOptions(ceres::DENSE_SCHUR, kMaxRefinementIterations, 1e-10, 1e-10);
  ceres::Solver::Summary summary;
  ceres::Solve(options, &problem, &summary);
  out.iterations = static_cast<int>(summary.iterations.size()) - 1;
  out.centre = Eigen::Vector2d(params[0], params[1]);
  out.fx = params[2], out.fy = params[3];
  for (int k = 0; k < 4; ++k) out.k[k] = params[4 + static_cast<size_t>(k)];
  out.p[0] = params[8], out.p[1] = params[9];
  double sum2 = 0;
  int count = 0;
  out.poses.resize(views.size());
  out.posed.assign(views.size(), false);
  for (size_t v = 0; v < views.size(); ++v) {
    if (!al[v].ok) continue;
    out.posed[v] = true;
    const double* pose = &params[kIntrinsics + 6 * v];
    out.poses[v] = PoseOf(pose);
    const Eigen::Matrix3d r = out.poses[v].RotationMatrix();
    for (size_t i = 0; i < views[v].pixel.size(); ++i) {
      double res[2];
      RadialResidual{views[v].board[i], views[v].pixel[i], out.pinhole}(params.data(), pose, res);
      sum2 += res[0] * res[0] + res[1] * res[1];
      ++count;
      const Eigen::Vector3d p =
          r * Eigen::Vector3d(views[v].board[i].x(), views[v].board[i].y(), 0) +
          out.poses[v].translation;
      out.widest = std::max(out.widest, std::atan2(p.head<2>().norm(), p.z()));
    }
  }
  out.rms = count ? std::sqrt(sum2 / count) : 0.0;
  const bool ok = std::isfinite(out.rms) && out.fx > 0 && out.fy > 0 && out.centre.allFinite();
  if (!ok || out.rms > kPoorStartPx) {
    throw NumericalFailure("orthocal's radial start did not converge (RMS " +
                           std::to_string(out.rms) + " px on its corners)");
  }
  char note[200];
  std::snprintf(note, sizeof note,
                "started from orthocal's radial model, %s (RMS %.4f px on up to %d corners per "
                "view, %d iterations; rays to %.1f degrees from the axis)",
                out.pinhole ? "pinhole" : "fisheye", out.rms, kCornersPerView, out.iterations,
                out.widest * 180 / M_PI);
  out.note = note;
  return out;
}

}  // namespace orthocal::camera
