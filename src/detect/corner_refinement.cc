#include "corner_refinement.h"

#include <algorithm>
#include <cmath>

#include <Eigen/Dense>

#include "orthocal/core/robust_statistics.h"
#include "orthocal/target/tag_family.h"

namespace orthocal::detect::internal {
namespace {

// A polynomial w = b0 + b1 t + b2 t² fitted to edge points in an edge-aligned frame.
struct EdgeCurve {
  Eigen::Vector2d origin, along, normal;
  Eigen::Vector3d b = Eigen::Vector3d::Zero();
  Eigen::Vector2d Point(double t) const {
    return origin + t * along + (b[0] + t * (b[1] + t * b[2])) * normal;
  }
  Eigen::Vector2d Tangent(double t) const {
    return (along + (b[1] + 2 * t * b[2]) * normal).normalized();
  }
};

// The standard normal quantile: Newton from the logistic approximation (p within [0.01, 0.99]).
double InverseNormal(double p) {
  double u = std::log(p / (1 - p)) / 1.702;
  for (int i = 0; i < 4; ++i) {
    const double cdf = 0.5 * std::erfc(-u / std::sqrt(2.0));
    const double pdf = std::exp(-0.5 * u * u) / std::sqrt(2.0 * M_PI);
    u -= (cdf - p) / pdf;
  }
  return u;
}

// What refining one corner works from: the tag on the board and its map into the image.
struct CornerContext {
  CornerContext(const BoardFrame& frame, const cv::Mat& image, double scale, const cv::Matx33d& hom,
                const LocalMap* map)
      : spec(frame.spec()),
        gray(image),
        full_scale(scale),
        s(frame.tag_size()),
        p(frame.pitch()),
        cell(frame.cell()),
        h(hom),
        bend(map) {}

  const target::TargetSpec& spec;
  const cv::Mat& gray;
  double full_scale = 0, s = 0, p = 0, cell = 0;
  const cv::Matx33d& h;
  const LocalMap* bend = nullptr;
  cv::Point2d c;          // the corner on the board
  Eigen::Vector2d start;  // where the map puts it
  // The two edges leaving the corner, towards corners k+1 and k−1, in board directions.
  Eigen::Vector2d dirs[2];
  double px_per_cell = 0;
  target::TagCells cells;
  // Along the edge: with corner squares, 2.4 cells each side of the corner; without, most of
  // the tag's side, so that the fit interpolates the corner rather than extrapolating to it.
  double reach = 0, square = 0, search = 0;
  int trow = 0, tcol = 0, border = 0;

  // Board → image: the neighbourhood's smooth map where there is one (it bends with the lens
  // and follows the scale's change across a tag), else the tag's homography.
  Eigen::Vector2d ToImage(double bx, double by) const {
    return bend ? (*bend)(Eigen::Vector2d(bx, by)) : Apply(h, bx, by);
  }
  // Is the tag cell that contains board point (bx, by) white?
  bool WhiteCell(double bx, double by) const {
    const int cc = static_cast<int>(std::floor((bx - tcol * p) / cell)) + cells.offset;
    const int rr = static_cast<int>(std::floor((trow * p + s - by) / cell)) + cells.offset;
    return cc >= 0 && rr >= 0 && cc < cells.cells && rr < cells.cells && cells.at(rr, cc) == 0;
  }
};

std::optional<Eigen::Vector3d> FitLevelPlane(const std::vector<Eigen::Vector3d>& pts) {
  if (pts.size() < 8) return std::nullopt;
  Eigen::MatrixXd a(pts.size(), 3);
  Eigen::VectorXd b(pts.size());
  for (size_t i = 0; i < pts.size(); ++i) {
    a.row(i) << 1.0, pts[i].x(), pts[i].y();
    b[i] = pts[i].z();
  }
  return Eigen::Vector3d(a.colPivHouseholderQr().solve(b));
}

// The tag's black and white levels, each a plane in the image (vignetting varies across a
// tag): black at the centres of the border's outer ring of cells, white in the gap beside
// each side, away from the corners. Their mean is each edge point's threshold. The ends of
// an edge's own profile would be biased where the border is thin: a 1-bit border is one cell,
// and its far edge's blur reaches into the profile.
struct TagLevels {
  std::optional<Eigen::Vector3d> black, white;
};

TagLevels MeasureTagLevels(const CornerContext& x) {
  std::vector<Eigen::Vector3d> black, white;
  const int n = x.cells.border_cells;
  for (int r = 0; r < n; ++r) {
    for (int q = 0; q < n; ++q) {
      if (r != 0 && r != n - 1 && q != 0 && q != n - 1) continue;
      const double bx = x.tcol * x.p + (q + 0.5) * x.cell,
                   by = x.trow * x.p + x.s - (r + 0.5) * x.cell;
      const Eigen::Vector2d px = x.ToImage(bx, by);
      if (const auto v = Sample(x.gray, px.x(), px.y())) black.emplace_back(px.x(), px.y(), *v);
    }
  }
  const double out = std::min(0.5 * x.spec.gap(), x.cell);
  const double s = x.s;
  for (int side = 0; side < 4; ++side) {
    for (double u = 1.5 * x.cell; u <= s - 1.5 * x.cell + 1e-9; u += x.cell) {
      const double bx = x.tcol * x.p + (side == 0 ? u : side == 1 ? s + out : side == 2 ? u : -out);
      const double by = x.trow * x.p + (side == 0 ? -out : side == 1 ? u : side == 2 ? s + out : u);
      const Eigen::Vector2d px = x.ToImage(bx, by);
      if (const auto v = Sample(x.gray, px.x(), px.y())) white.emplace_back(px.x(), px.y(), *v);
    }
  }
  return {FitLevelPlane(black), FitLevelPlane(white)};
}

// Edge samples: the tag's outer edge (black inside), the corner square's edge continuing it
// (black on the other side), and the border's inner edge where a white cell follows it
// (black outside, a known border width away). Under blur and a nonlinear response every
// edge appears shifted towards its white side by the same δ, which the fit estimates from
// the opposite polarities, so that b0 is the true edge.
struct Candidate {
  double t;        // cells along d
  double depth;    // cells along `inward`
  int black_side;  // +1: black towards `inward`
};

// About 1 px apart, in cells.
double StepCells(const CornerContext& x) {
  return std::max(0.1, std::min(0.3, 1.0 / x.px_per_cell));
}

std::vector<Candidate> EdgeCandidates(const CornerContext& x, const Eigen::Vector2d& d,
                                      const Eigen::Vector2d& inward) {
  std::vector<Candidate> candidates;
  const double step_cells = StepCells(x), cell = x.cell;
  for (double tc = 0.6; tc <= x.reach + 1e-9; tc += step_cells) candidates.push_back({tc, 0.0, +1});
  for (double tc = 0.6; tc <= std::min(x.reach, x.square) + 1e-9; tc += step_cells)
    candidates.push_back({-tc, 0.0, -1});
  for (double tc = x.border + 0.4; tc <= std::max(x.reach, x.border + 2.0) + 1e-9;
       tc += step_cells) {
    const double bx = x.c.x + d.x() * tc * cell + inward.x() * (x.border + 0.5) * cell;
    const double by = x.c.y + d.y() * tc * cell + inward.y() * (x.border + 0.5) * cell;
    // Away from the ends of a white run, where the inner edge turns a corner.
    const double ax = d.x() * 0.4 * cell, ay = d.y() * 0.4 * cell;
    if (x.WhiteCell(bx, by) && x.WhiteCell(bx - ax, by - ay) && x.WhiteCell(bx + ax, by + ay)) {
      candidates.push_back({tc, static_cast<double>(x.border), -1});
    }
  }
  return candidates;
}

// The ramp pixels of one edge: where each is, its probit towards black, the polarity of the
// stretch of edge it lies on, that stretch's offset from the outer edge across it (px), and
// whether it is on the tag's own outer edge.
struct EdgeSamples {
  std::vector<Eigen::Vector2d> points;
  std::vector<double> polarity, offset, probit;
  std::vector<char> outer;
  std::vector<int> stretch;       // which stretch each pixel is from
  std::vector<double> shortfall;  // per stretch
};

// Adds the ramp pixels of candidate `cand`'s stretch of edge to `out`.
void SampleStretch(const CornerContext& x, const TagLevels& levels, const Eigen::Vector2d& d,
                   const Eigen::Vector2d& inward, const EdgeCurve& curve, const Candidate& cand,
                   EdgeSamples* out) {
  const double cell = x.cell;
  const double bx = x.c.x + d.x() * cand.t * cell + inward.x() * cand.depth * cell;
  const double by = x.c.y + d.y() * cand.t * cell + inward.y() * cand.depth * cell;
  const Eigen::Vector2d q = x.ToImage(bx, by);
  const Eigen::Vector2d q_in = x.ToImage(bx + inward.x() * cell, by + inward.y() * cell);
  const Eigen::Vector2d nq = (q_in - q).normalized();  // across the edge, towards `inward`
  // A degenerate map (a point at infinity) gives no pixels.
  if (!(std::abs(q.x()) < 1e6 && std::abs(q.y()) < 1e6 && nq.allFinite())) return;
  const Eigen::Vector2d eq(-nq.y(), nq.x());
  const double local_search =
      cand.depth > 0 ? std::min(x.search, 0.45 * (q_in - q).norm()) : x.search;
  const double half = 0.5 * StepCells(x) * x.px_per_cell;
  // The pixels of this stretch of edge: within half a step along it, local_search across.
  // The two sides' levels, for the checks, from a stretch at least 3 px long.
  const double wide = std::max(half, 1.5);
  const double rx = std::abs(eq.x()) * wide + std::abs(nq.x()) * local_search;
  const double ry = std::abs(eq.y()) * wide + std::abs(nq.y()) * local_search;
  const int x0 = static_cast<int>(std::ceil(q.x() - rx)),
            x1 = static_cast<int>(std::floor(q.x() + rx));
  const int y0 = static_cast<int>(std::ceil(q.y() - ry)),
            y1 = static_cast<int>(std::floor(q.y() + ry));
  if (x0 < 0 || y0 < 0 || x1 >= x.gray.cols || y1 >= x.gray.rows) return;
  struct Pix {
    Eigen::Vector2d x;
    double across, value;
  };
  std::vector<Pix> pix;
  double lo_sum = 0, hi_sum = 0;
  int lo_n = 0, hi_n = 0;
  for (int yy = y0; yy <= y1; ++yy) {
    for (int xx = x0; xx <= x1; ++xx) {
      const Eigen::Vector2d at(xx, yy);
      const double al = (at - q).dot(eq), ac = (at - q).dot(nq);
      if (std::abs(al) > wide || std::abs(ac) > local_search) continue;
      const double v = Pixel(x.gray, xx, yy);
      if (al >= -half && al < half) pix.push_back({at, ac, v});
      if (ac < -0.5 * local_search) lo_sum += v, ++lo_n;
      if (ac > 0.5 * local_search) hi_sum += v, ++hi_n;
    }
  }
  if (lo_n == 0 || hi_n == 0) return;
  const double lo_end = lo_sum / lo_n, hi_end = hi_sum / hi_n;
  // The black side must be where the board says it is.
  if ((cand.black_side > 0) != (hi_end < lo_end)) return;
  if (std::abs(hi_end - lo_end) < 0.05 * x.full_scale) return;
  double black_level = std::min(lo_end, hi_end), white_level = std::max(lo_end, hi_end);
  if (levels.black && levels.white) {
    const Eigen::Vector3d at(1.0, q.x(), q.y());
    black_level = at.dot(*levels.black);
    white_level = at.dot(*levels.white);
    const double range = white_level - black_level;
    if (!(range > 0.05 * x.full_scale)) return;
  }
  // How far this stretch's sides fall short of the tag's black and white, as a fraction of the
  // contrast (see DropUnlikeStretches).
  const double shortfall =
      std::max(std::min(lo_end, hi_end) - black_level, white_level - std::max(lo_end, hi_end)) /
      (white_level - black_level);
  const int stretch = static_cast<int>(out->shortfall.size());
  out->shortfall.push_back(shortfall);
  const double towards_black = cand.black_side * nq.dot(curve.normal);
  const double pol = towards_black > 0 ? 1.0 : -1.0;
  // Where this sample's edge lies relative to the outer edge, across it, in px.
  const Eigen::Vector2d q_outer =
      x.ToImage(x.c.x + d.x() * cand.t * cell, x.c.y + d.y() * cand.t * cell);
  const double off = (q - q_outer).dot(curve.normal);
  for (const Pix& px : pix) {
    // The fraction of black the pixel sees; its probit is the distance into black over σ.
    const double frac = (white_level - px.value) / (white_level - black_level);
    if (!(frac > 0.04 && frac < 0.96)) continue;
    out->points.push_back(px.x);
    out->polarity.push_back(pol);
    out->outer.push_back(cand.depth == 0 && cand.black_side > 0);
    out->offset.push_back(off);
    out->probit.push_back(InverseNormal(frac));
    out->stretch.push_back(stretch);
  }
}

// A stretch whose sides fall short of the tag's black and white by more than the others' do is
// not the board's edge: a card or a shadow over a corner square, a neighbour hidden. Blur and
// small cells make every stretch fall short alike, so each is judged against the edge's median.
void DropUnlikeStretches(EdgeSamples* e) {
  if (e->shortfall.size() < 3) return;
  const double typical = UpperMedian(e->shortfall);
  EdgeSamples kept;
  kept.shortfall = e->shortfall;
  for (size_t i = 0; i < e->points.size(); ++i) {
    if (e->shortfall[e->stretch[i]] > typical + 0.2) continue;
    kept.points.push_back(e->points[i]);
    kept.polarity.push_back(e->polarity[i]);
    kept.offset.push_back(e->offset[i]);
    kept.probit.push_back(e->probit[i]);
    kept.outer.push_back(e->outer[i]);
    kept.stretch.push_back(e->stretch[i]);
  }
  *e = std::move(kept);
}

// A line where the corner squares continue the edge through the corner, so that the fit
// interpolates it: the curvature over ±2.4 cells costs less than a quadratic's noise there
// (simulated 2-bit grid, noise 1.5 DN: 0.051 -> 0.036 px RMS). A quadratic where the
// corner is extrapolated from one side, over most of the tag's side.
// Each pixel's probit towards black, oriented along the curve's normal, is linear in its
// position across: y = β (a − w(t) − δ·polarity), with w(t) = b0 + b1 t + b2 t² the edge and
// β = 1/σ. Regressed as y = c0 + c1 t + c2 t² + β a + c4 polarity: the probit is the noisy
// side, and the band of pixels taken (a selection on a) does not bias it. Rows are weighted
// by the normal density at the probit, as a probit's noise grows in the tails. δ, the shift
// towards white that blur and a nonlinear response give every edge, is fitted where both
// polarities are seen, and otherwise given.
struct EdgeFit {
  Eigen::Vector3d curve = Eigen::Vector3d::Zero();  // b0, b1, b2 (t in cells)
  double delta = 0, curvature_se = 0, beta = 1;
  bool ok = false;
};

class EdgeRegression {
 public:
  // `fixed_b2`: the edge's curvature where a smooth map gives it.
  EdgeRegression(const CornerContext& x, const EdgeSamples& e, const EdgeCurve& curve,
                 std::optional<double> fixed_b2)
      : x_(x), e_(e), curve_(curve), fixed_b2_(fixed_b2) {}

  // Along the edge, in cells (for conditioning).
  double Along(int i) const { return (e_.points[i] - x_.start).dot(curve_.along) / x_.px_per_cell; }

  EdgeFit Solve(const std::vector<int>& rows, bool quadratic, bool fit_delta,
                std::optional<double> given) const {
    if (fixed_b2_) quadratic = false;
    const int cols = 3 + (quadratic ? 1 : 0) + (fit_delta ? 1 : 0);
    Eigen::MatrixXd as(rows.size(), cols);
    Eigen::VectorXd ys(rows.size());
    for (size_t r = 0; r < rows.size(); ++r) {
      const int i = rows[r];
      const double tt = Along(i);
      double across = (e_.points[i] - x_.start).dot(curve_.normal) - e_.offset[i];
      if (!fit_delta && given) across -= *given * e_.polarity[i];
      if (fixed_b2_) across -= *fixed_b2_ * tt * tt;
      const double weight = std::exp(-0.5 * e_.probit[i] * e_.probit[i]);
      int j = 0;
      as(r, j++) = weight;
      as(r, j++) = weight * tt;
      if (quadratic) as(r, j++) = weight * tt * tt;
      as(r, j++) = weight * across;
      if (fit_delta) as(r, j++) = weight * e_.polarity[i];
      ys[r] = weight * e_.polarity[i] * e_.probit[i];
    }
    EdgeFit fit;
    if (static_cast<int>(rows.size()) < cols + 3) return fit;
    const Eigen::VectorXd c = as.colPivHouseholderQr().solve(ys);
    const double beta = c[quadratic ? 3 : 2];
    if (!(beta > 0.2)) return fit;  // an edge sharper than σ = 5 px, and rising towards black
    fit.beta = beta;
    fit.curve << -c[0] / beta, -c[1] / beta, quadratic ? -c[2] / beta : fixed_b2_.value_or(0.0);
    if (fit_delta) fit.delta = -c[cols - 1] / beta;
    if (quadratic) {
      const double s2 = (as * c - ys).squaredNorm() / (rows.size() - cols);
      const Eigen::MatrixXd cov = s2 * (as.transpose() * as).inverse();
      fit.curvature_se = std::sqrt(std::max(0.0, cov(2, 2))) / beta;
    }
    fit.ok = true;
    return fit;
  }

  // `rows` without the pixels `fit` does not explain (a neighbouring structure caught by the
  // search, a noise spike): residuals across, in px. δ stays determined only while both
  // polarities remain, so with `both` the rows are kept whole unless both remain.
  std::vector<int> Trimmed(const std::vector<int>& rows, const EdgeFit& fit, bool both,
                           std::optional<double> delta) const {
    std::vector<double> r(rows.size());
    for (size_t k = 0; k < rows.size(); ++k) {
      const int i = rows[k];  // the residual of row k is that of sample i
      const double tt = Along(i);
      const double edge = fit.curve[0] + tt * (fit.curve[1] + tt * fit.curve[2]) +
                          (both ? fit.delta : delta.value_or(0.0)) * e_.polarity[i];
      r[k] = std::abs((e_.points[i] - x_.start).dot(curve_.normal) - e_.offset[i] - edge -
                      e_.polarity[i] * e_.probit[i] / fit.beta);
    }
    const double limit = std::max(0.1, 3.0 * kMadToSigma * UpperMedian(r));
    std::vector<int> keep;
    bool kept_positive = false, kept_negative = false;
    for (size_t i = 0; i < rows.size(); ++i) {
      if (r[i] > limit) continue;
      keep.push_back(rows[i]);
      (e_.polarity[rows[i]] > 0 ? kept_positive : kept_negative) = true;
    }
    return !both || (kept_positive && kept_negative) ? keep : rows;
  }

 private:
  const CornerContext& x_;
  const EdgeSamples& e_;
  const EdgeCurve& curve_;
  std::optional<double> fixed_b2_;
};

// The edge's curvature where a smooth map of the neighbourhood gives it: fitted to the map
// along the edge, in the same frame and units as the fit's.
std::optional<double> CurvatureFromMap(const CornerContext& x, const Eigen::Vector2d& d,
                                       const EdgeCurve& curve) {
  if (!x.bend) return std::nullopt;
  const Eigen::Vector2d m0 = (*x.bend)(Eigen::Vector2d(x.c.x, x.c.y));
  Eigen::MatrixXd qa(9, 3);
  Eigen::VectorXd qw(9);
  for (int i = 0; i < 9; ++i) {
    const double lo = x.spec.corner_squares ? -std::min(x.reach, x.square) : 0.0;
    const double tc = lo + i * (x.reach - lo) / 8.0;
    const Eigen::Vector2d mi =
        (*x.bend)(Eigen::Vector2d(x.c.x + d.x() * tc * x.cell, x.c.y + d.y() * tc * x.cell)) - m0;
    const double tt = mi.dot(curve.along) / x.px_per_cell;
    qa.row(i) << 1, tt, tt * tt;
    qw[i] = mi.dot(curve.normal);
  }
  return Eigen::Vector3d(qa.colPivHouseholderQr().solve(qw))[2];
}

// Edge e of the corner (0: towards corner k+1, 1: towards k−1) fitted into `curve`; false where
// too few ramp pixels were found or the fit failed.
bool FitEdge(const CornerContext& x, const TagLevels& levels, int e, std::optional<double> delta,
             std::vector<double>* deltas, EdgeCurve* out) {
  const Eigen::Vector2d d = x.dirs[e], inward = x.dirs[1 - e];
  const Eigen::Vector2d along_img =
      (x.ToImage(x.c.x + d.x() * x.cell, x.c.y + d.y() * x.cell) - x.start).normalized();
  EdgeCurve& curve = *out;
  curve.origin = x.start;
  curve.along = along_img;
  curve.normal = Eigen::Vector2d(-along_img.y(), along_img.x());
  EdgeSamples samples;
  for (const Candidate& cand : EdgeCandidates(x, d, inward))
    SampleStretch(x, levels, d, inward, curve, cand, &samples);
  // From a start already refined (the passes given δ): a start some px off the corner moves
  // every stretch off its structure, and the comparison means nothing.
  if (delta) DropUnlikeStretches(&samples);
  if (samples.points.size() < 8) return false;
  const std::vector<double>& polarity = samples.polarity;
  bool both = false;  // fit δ here, where both polarities are seen
  for (size_t i = 1; i < polarity.size(); ++i) both = both || polarity[i] != polarity[0];
  const EdgeRegression regression(x, samples, curve, CurvatureFromMap(x, d, curve));
  std::vector<int> rows;
  for (size_t i = 0; i < samples.points.size(); ++i) rows.push_back(static_cast<int>(i));
  // Without corner squares the corner is extrapolated from one side over most of the tag's
  // side, where a lens bends it: a quadratic, kept where its curvature is significant.
  // Corner squares continue the edge through the corner, and a line interpolates it.
  const bool may_bend = !x.spec.corner_squares;
  EdgeFit fit = regression.Solve(rows, may_bend, both, delta);
  if (!fit.ok) return false;
  // Once more without the pixels the first fit does not explain.
  rows = regression.Trimmed(rows, fit, both, delta);
  fit = regression.Solve(rows, may_bend, both, delta);
  if (!fit.ok) return false;
  const double ppc = x.px_per_cell;
  curve.b << fit.curve[0], fit.curve[1] / ppc, fit.curve[2] / (ppc * ppc);
  if (both && deltas) {
    // The shift of the outer edge alone, fitted as an edge seen with one polarity is, from
    // where both polarities put it: what such edges are corrected by.
    std::vector<int> outer_rows;
    double outer_polarity = 0;
    for (int i : rows) {
      if (!samples.outer[i]) continue;
      outer_rows.push_back(i);
      outer_polarity = polarity[i];
    }
    const EdgeFit one_sided =
        regression.Solve(outer_rows, fit.curve[2] != 0.0, false, std::nullopt);
    if (one_sided.ok && outer_rows.size() >= 8)
      deltas->push_back((one_sided.curve[0] - fit.curve[0]) * outer_polarity);
  }
  return true;
}

// Where the two curves meet: intersect their tangents, re-take the tangents there, repeat.
// nullopt where they are parallel or the meeting point is implausibly far from `start`.
std::optional<Eigen::Vector2d> Meeting(const EdgeCurve (&curves)[2], const Eigen::Vector2d& start,
                                       double px_per_cell) {
  double t0 = 0, t1 = 0;
  Eigen::Vector2d x = start;
  for (int it = 0; it < 5; ++it) {
    const Eigen::Vector2d p0 = curves[0].Point(t0), d0 = curves[0].Tangent(t0);
    const Eigen::Vector2d p1 = curves[1].Point(t1), d1 = curves[1].Tangent(t1);
    Eigen::Matrix2d m;
    m << d0, -d1;
    if (std::abs(m.determinant()) < 1e-6) return std::nullopt;
    const Eigen::Vector2d st = m.inverse() * (p1 - p0);
    x = p0 + st[0] * d0;
    t0 = (x - curves[0].origin).dot(curves[0].along);
    t1 = (x - curves[1].origin).dot(curves[1].along);
  }
  if ((x - start).norm() > 0.6 * px_per_cell + 1.0) return std::nullopt;
  return x;
}

}  // namespace

CornerRefiner::CornerRefiner(const BoardFrame& frame, const cv::Mat& gray, double full_scale)
    : frame_(frame), gray_(gray), full_scale_(full_scale) {}

std::optional<Eigen::Vector2d> CornerRefiner::Refine(const FoundTag& t, const cv::Matx33d& h, int k,
                                                     std::optional<double> delta,
                                                     std::vector<double>* deltas,
                                                     const LocalMap* bend) const {
  CornerContext x(frame_, gray_, full_scale_, h, bend);
  x.c = frame_.Corner(t.id, k);
  x.start = x.ToImage(x.c.x, x.c.y);
  const cv::Point2d next = frame_.Corner(t.id, (k + 1) % 4),
                    prev = frame_.Corner(t.id, (k + 3) % 4);
  x.dirs[0] = Eigen::Vector2d(next.x - x.c.x, next.y - x.c.y).normalized();
  x.dirs[1] = Eigen::Vector2d(prev.x - x.c.x, prev.y - x.c.y).normalized();
  x.px_per_cell = (x.ToImage(x.c.x + x.cell, x.c.y) - x.start).norm();
  if (!(x.px_per_cell > 1.2 && x.px_per_cell < 1e4))
    return std::nullopt;  // too small to refine reliably (or degenerate)
  x.cells = target::GetTagCells(x.spec.family, t.id, x.spec.border_bits);
  x.reach = x.spec.corner_squares ? 2.4 : x.cells.border_cells - 0.6;
  x.square = x.spec.corner_squares ? 0.9 * x.spec.gap() / x.cell : 0.0;
  x.search = std::clamp(0.45 * x.px_per_cell, 1.5, 4.0);
  const auto row_col = frame_.RowCol(t.id);
  x.trow = row_col.first, x.tcol = row_col.second;
  x.border = x.cells.offset == 0 ? (x.spec.border_bits == 2 ? 2 : 1) : 1;
  const TagLevels levels = MeasureTagLevels(x);
  EdgeCurve curves[2];
  for (int e = 0; e < 2; ++e) {
    if (!FitEdge(x, levels, e, delta, deltas, &curves[e])) return std::nullopt;
  }
  return Meeting(curves, x.start, x.px_per_cell);
}

CornerFlags RefineAllCorners(const BoardFrame& frame, const CornerRefiner& refiner, TagSet* tags) {
  CornerFlags refined;
  for (auto& [id, t] : *tags) refined[id] = {false, false, false, false};
  std::map<int, double> tag_delta;
  std::optional<double> image_delta;
  for (int pass = 0; pass < 3; ++pass) {
    std::vector<double> all_deltas;
    for (auto& [id, t] : *tags) {
      const auto h = frame.TagHomography(t);
      if (!h) continue;
      // Edges seen with both polarities fit their own δ; the others take the tag's median from
      // the pass before, or the image's. (One δ for the whole image is better with a linear
      // response, worse under gamma 2.2: measured on the simulator, see docs/detection.md.)
      std::optional<double> delta;
      if (pass >= 1)
        delta = tag_delta.count(id) ? std::optional<double>(tag_delta[id]) : image_delta;
      std::vector<double> deltas;
      // The homography of the neighbours' corners, to repair a corner libapriltag misplaced.
      const std::optional<cv::Matx33d> neighbour_h =
          pass == 0 ? frame.NeighbourHomography(*tags, id) : std::nullopt;
      std::optional<LocalMap> bend =
          pass == 2 ? frame.NeighbourhoodMap(*tags, id, true) : std::nullopt;
      if (pass == 2 && !bend) bend = frame.NeighbourhoodMap(*tags, id, true, 2);
      std::array<Eigen::Vector2d, 4> next;
      for (int k = 0; k < 4; ++k) {
        std::optional<Eigen::Vector2d> x =
            refiner.Refine(t, *h, k, delta, &deltas, bend ? &*bend : nullptr);
        if (!x && neighbour_h) {
          // libapriltag sometimes puts one corner of a quad on a corner square's far corner;
          // start again from where the neighbours put it, with this tag's other corners.
          FoundTag moved = t;
          const cv::Point2d bc = frame.Corner(id, k);
          moved.corners[k] = Apply(*neighbour_h, bc.x, bc.y);
          if (const auto hm = frame.TagHomography(moved))
            x = refiner.Refine(moved, *hm, k, delta, nullptr, nullptr);
        }
        refined[id][k] =
            refined[id][k] || x.has_value();  // a pass that fails keeps the last refined place
        next[k] = x ? *x : t.corners[k];
      }
      t.corners = next;
      if (!deltas.empty()) {
        all_deltas.insert(all_deltas.end(), deltas.begin(), deltas.end());
        tag_delta[id] = UpperMedian(deltas);
      }
    }
    if (!all_deltas.empty()) {
      image_delta = UpperMedian(all_deltas);
    }
  }
  return refined;
}

}  // namespace orthocal::detect::internal
