#include "lens_problem.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <Eigen/QR>

#include "orthocal/core/error.h"
#include "orthocal/detect/corner_observations.h"

namespace orthocal::camera {
namespace {

// The lens's scaling: isotropic about the axis in u (so that radial terms are radial), the
// level's range to [-1, 1].
AxisScaling LensScaling(const Eigen::MatrixXd& x) {
  double h = 0;
  for (Eigen::Index i = 0; i < x.rows(); ++i)
    h = std::max({h, std::abs(x(i, 0)), std::abs(x(i, 1))});
  const AxisScaling level = AxisScaling::FromPoints(x.col(2));
  return AxisScaling::FromCenterAndHalfRange(
      Eigen::Vector3d(0, 0, level.center()[0]),
      Eigen::Vector3d(h > 0 ? h : 1.0, h > 0 ? h : 1.0, level.half_range()[0]));
}

}  // namespace

int UsedPoints(const std::vector<BoardView>& views) {
  int n = 0;
  for (const BoardView& v : views) n += v.excluded ? 0 : v.used_count();
  return n;
}

int UsedViews(const std::vector<BoardView>& views) {
  int n = 0;
  for (const BoardView& v : views) n += v.excluded ? 0 : 1;
  return n;
}

std::vector<BoardView> ViewsOf(const detect::ManifestDetection& detections) {
  const std::vector<std::string> ids = detect::ViewIds(detections);
  std::vector<BoardView> views(ids.size());
  for (size_t v = 0; v < ids.size(); ++v) views[v].id = ids[v];
  for (const detect::CaptureDetection& c : detections.captures) {
    BoardView& v =
        views[static_cast<size_t>(std::find(ids.begin(), ids.end(), c.pose) - ids.begin())];
    v.images.push_back(c.image);
  }
  for (const detect::CornerObservation& k : detect::CornerObservations(detections)) {
    Observation o;
    o.capture = k.capture;
    o.tag = k.tag;
    o.corner = k.corner;
    o.key = k.tag * 4 + k.corner;
    o.board = Eigen::Vector3d(k.board_x, k.board_y, k.board_z);
    o.level = k.level;
    o.pixel = Eigen::Vector2d(k.pixel_x, k.pixel_y);
    views[static_cast<size_t>(k.view)].obs.push_back(o);
  }
  return views;
}

bool SpansThePlane(const BoardView& v) {
  if (v.obs.size() < 3) return false;
  const Eigen::Vector3d a = v.obs.front().board;
  double extent = 0;
  Eigen::Vector3d far = a;
  for (const Observation& o : v.obs) {
    if ((o.board - a).norm() > extent) extent = (o.board - a).norm(), far = o.board;
  }
  if (!(extent > 0)) return false;
  const Eigen::Vector3d dir = (far - a) / extent;
  for (const Observation& o : v.obs) {
    if ((o.board - a).cross(dir).norm() > 1e-3 * extent) return true;
  }
  return false;
}

double WidestRay(const std::vector<BoardView>& views) {
  double widest = 0;
  for (const BoardView& v : views) {
    if (v.excluded) continue;
    const Eigen::Matrix3d r = v.pose.RotationMatrix();
    for (const Observation& o : v.obs) {
      if (!o.used) continue;
      const Eigen::Vector3d p = r * o.board + v.pose.translation;
      widest = std::max(widest, std::atan2(std::hypot(p.x(), p.y()), p.z()));
    }
  }
  return widest;
}

ExponentSet LensExponents(int degree, int level_degree) {
  return ExponentSet::TensorWithPlaneTotal({degree, degree, level_degree}, degree);
}
ExponentSet LensExponents(const LensShape& s) { return LensExponents(s.radial, s.level_degree); }

int LensTerms(int degree, int level_degree) {
  return (degree + 1) * (degree + 2) / 2 * (level_degree + 1);
}
int LensTerms(const LensShape& s) {
  int radial = 0;
  for (int g = s.degree + 1; g <= s.radial; ++g) radial += g % 2 == 1 ? 1 : 0;
  return ((s.degree + 1) * (s.degree + 2) / 2 + radial) * (s.level_degree + 1);
}

std::string ShapeLabel(const LensShape& s) {
  return model::CoreName(s.core) + " degree " + std::to_string(s.degree) +
         (s.radial > s.degree ? " + radial to " + std::to_string(s.radial) : "") +
         (s.level_degree ? ", level degree " + std::to_string(s.level_degree) : "");
}

std::string ShapeDegrees(const LensShape& s) {
  return std::to_string(s.degree) + (s.radial > s.degree ? "+r" + std::to_string(s.radial) : "");
}

// The rows R with R a = 0 that keep component k's terms of degree g in (degree, radial] radial:
// for each level power, the degree-g coefficients are a multiple of t_k·|t|^(g−1) (odd g) or
// vanish (even g). pixel_x gains t1·g1(|t|) and pixel_y t2·g2(|t|), as a lens symmetric about
// its axis does (an aspect ratio, no skew in the high orders); what is not symmetric lives in
// the full terms up to `degree`. (Letting pixel_x carry t2·|t|^(g−1) too held out worse on
// every set of docs/comparison.md.)
Eigen::MatrixXd RadialConstraints(const ExponentSet& e, const LensShape& s, int component) {
  std::vector<Eigen::VectorXd> rows;
  for (int l = 0; l <= s.level_degree; ++l) {
    for (int g = s.degree + 1; g <= s.radial; ++g) {
      // The degree-g monomials at this level power: t1^i t2^(g−i), i = 0..g.
      std::vector<int> index(static_cast<size_t>(g + 1));
      for (int i = 0; i <= g; ++i) index[static_cast<size_t>(i)] = *e.Find({i, g - i, l});
      Eigen::MatrixXd allowed(g + 1, g % 2 == 1 ? 1 : 0);
      if (g % 2 == 1) {
        const int k = (g - 1) / 2;
        allowed.setZero();
        double binomial = 1;
        for (int a = 0; a <= k; ++a) {
          // t1 · t1^(2a) t2^(2(k−a)) for pixel_x, t2 · t1^(2a) t2^(2(k−a)) for pixel_y
          allowed(component == 0 ? 2 * a + 1 : 2 * a, 0) = binomial;
          binomial = binomial * (k - a) / (a + 1);
        }
      }
      // The complement of the allowed span, orthonormal.
      Eigen::MatrixXd complement;
      if (allowed.cols() == 0) {
        complement = Eigen::MatrixXd::Identity(g + 1, g + 1);
      } else {
        Eigen::HouseholderQR<Eigen::MatrixXd> qr(allowed);
        const Eigen::MatrixXd q = qr.householderQ() * Eigen::MatrixXd::Identity(g + 1, g + 1);
        complement = q.rightCols(g + 1 - allowed.cols());
      }
      for (Eigen::Index c = 0; c < complement.cols(); ++c) {
        Eigen::VectorXd row = Eigen::VectorXd::Zero(e.size());
        for (int i = 0; i <= g; ++i) row[index[static_cast<size_t>(i)]] = complement(i, c);
        rows.push_back(row);
      }
    }
  }
  Eigen::MatrixXd out(static_cast<Eigen::Index>(rows.size()), e.size());
  for (size_t r = 0; r < rows.size(); ++r)
    out.row(static_cast<Eigen::Index>(r)) = rows[r].transpose();
  return out;
}

LensFit FitLens(const std::vector<BoardView>& views, const LensShape& shape, const Gauge& gauge,
                double q, bool values) {
  LensFit out;
  out.shape = shape;
  const int n = UsedPoints(views);
  Eigen::MatrixXd x(n, 3), z(n, 2);
  int row = 0;
  for (size_t vi = 0; vi < views.size(); ++vi) {
    const BoardView& v = views[vi];
    if (v.excluded) continue;
    const Eigen::Matrix3d r = v.pose.RotationMatrix();
    for (size_t k = 0; k < v.obs.size(); ++k) {
      const Observation& o = v.obs[k];
      if (!o.used) continue;
      const Eigen::Vector2d u = model::CoreFromPoint(shape.core, r * o.board + v.pose.translation);
      x.row(row) << u.x(), u.y(), o.level;
      z.row(row) << o.pixel.x(), o.pixel.y();
      out.rows.emplace_back(static_cast<int>(vi), static_cast<int>(k));
      ++row;
    }
  }
  if (!x.allFinite()) {
    throw NumericalFailure(
        "a corner lies outside the " + model::CoreName(shape.core) +
        " core at the current poses (behind the camera, or too far from the axis)");
  }
  ScatteredFitOptions options;
  options.q = q;
  options.constraints = gauge.Constraints();
  options.values = values;
  options.input_names = {"u1", "u2", "level"};
  options.output_names = {"pixel_x", "pixel_y"};
  const ExponentSet exponents = LensExponents(shape);
  if (shape.radial > shape.degree) {
    options.monomial_constraints = {RadialConstraints(exponents, shape, 0),
                                    RadialConstraints(exponents, shape, 1)};
  }
  out.fit = FitScattered(exponents, x, z, LensScaling(x), options);
  out.rms = std::sqrt(out.fit.residuals.squaredNorm() / std::max(1, n));
  out.x = std::move(x);
  return out;
}

const LensFit& WithValues(const LensFit& f, const std::vector<BoardView>& views, const Gauge& gauge,
                          double q, std::optional<LensFit>* refit) {
  if (f.fit.values.size()) return f;
  *refit = FitLens(views, f.shape, gauge, q, true);
  return **refit;
}

std::map<int, std::vector<int>> RowsByView(const LensFit& f) {
  std::map<int, std::vector<int>> out;
  for (size_t r = 0; r < f.rows.size(); ++r) out[f.rows[r].first].push_back(static_cast<int>(r));
  return out;
}

std::map<int, double> ViewRms(const LensFit& f) {
  std::map<int, double> out;
  for (const auto& [vi, rows] : RowsByView(f)) {
    double s = 0;
    for (int r : rows) s += f.fit.residuals.row(r).squaredNorm();
    out[vi] = std::sqrt(s / static_cast<double>(rows.size()));
  }
  return out;
}

model::ModelComponent Component(const PolynomialMap& map, int k, const std::string& name,
                                const std::string& unit, const std::vector<std::string>& inputs,
                                std::vector<int> degrees, int total) {
  model::ModelComponent c;
  c.name = name;
  c.unit = unit;
  c.map = PolynomialMap(map.exponents(), map.scaling(), map.coefficients().col(k), inputs, {name});
  c.degrees = std::move(degrees);
  c.board_total = total;
  c.basis = "general";
  return c;
}

std::vector<Eigen::Vector2d> FrameGrid(int width, int height, double step) {
  std::vector<Eigen::Vector2d> out;
  for (double y = 0.5 * step; y < height; y += step) {
    for (double x = 0.5 * step; x < width; x += step) out.emplace_back(x - 0.5, y - 0.5);
  }
  return out;
}

std::vector<model::ModelComponent> ForwardComponents(const PolynomialMap& map,
                                                     const LensShape& shape) {
  const std::vector<int> degrees = {shape.radial, shape.radial, shape.level_degree};
  return {Component(map, 0, "pixel_x", "px", {"u1", "u2", "level"}, degrees, shape.radial),
          Component(map, 1, "pixel_y", "px", {"u1", "u2", "level"}, degrees, shape.radial)};
}

}  // namespace orthocal::camera
