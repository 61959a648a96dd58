#include "saddle_refinement.h"

#include <algorithm>
#include <cmath>

#include <Eigen/Dense>

#include "board_frame.h"
#include "orthocal/core/robust_statistics.h"

namespace orthocal::detect::internal {
namespace {
// The narrowest white strip (px across) beside an edge a corner is refined from: a ChArUco
// marker closer to the edge than that leaves no white level to read (one corner of a fisheye's
// steep view came out 1.01 px off from a 1.9 px strip). A chessboard's is its square.
constexpr double kMinStrip = 2.0;

// Board (squares) → image near one corner: the homography of the grid's corners around it (its
// 3 × 3 neighbourhood, or 5 × 5 where fewer than 6 of those are known). Perspective it follows
// exactly; the lens's bending within a square the edge fit takes up itself.
class NearMap {
 public:
  NearMap(const SaddleGrid& grid, int r, int c) {
    std::vector<Eigen::Vector2d> board, pixel;
    for (int reach = 1; reach <= 2 && board.size() < 6; ++reach) {
      board.clear();
      pixel.clear();
      for (int rr = std::max(0, r - reach); rr <= std::min(grid.rows - 1, r + reach); ++rr) {
        for (int cc = std::max(0, c - reach); cc <= std::min(grid.cols - 1, c + reach); ++cc) {
          if (!grid(rr, cc)) continue;
          board.emplace_back(cc - c, rr - r);
          pixel.push_back(*grid(rr, cc));
        }
      }
    }
    if (board.size() < 4) return;
    // The direct linear fit with h33 = 1, in coordinates centred on the corner (board) and on
    // the points' mean, in units of their spread (pixels): well conditioned, and no iterations.
    Eigen::Vector2d mean = Eigen::Vector2d::Zero();
    for (const Eigen::Vector2d& p : pixel) mean += p;
    mean /= static_cast<double>(pixel.size());
    double spread = 0;
    for (const Eigen::Vector2d& p : pixel) spread += (p - mean).norm();
    spread = std::max(1e-9, spread / static_cast<double>(pixel.size()));
    Eigen::MatrixXd a(2 * board.size(), 8);
    Eigen::VectorXd b(2 * board.size());
    for (size_t i = 0; i < board.size(); ++i) {
      const double u = board[i].x(), v = board[i].y();
      const Eigen::Vector2d q = (pixel[i] - mean) / spread;
      const Eigen::Index k = 2 * static_cast<Eigen::Index>(i);
      a.row(k) << u, v, 1, 0, 0, 0, -u * q.x(), -v * q.x();
      a.row(k + 1) << 0, 0, 0, u, v, 1, -u * q.y(), -v * q.y();
      b[k] = q.x();
      b[k + 1] = q.y();
    }
    const Eigen::VectorXd h = a.colPivHouseholderQr().solve(b);
    if (!h.allFinite()) return;
    h_ << h[0], h[1], h[2], h[3], h[4], h[5], h[6], h[7], 1.0;
    centre_ = Eigen::Vector2d(c, r);
    mean_ = mean;
    spread_ = spread;
    ok_ = true;
  }
  bool ok() const { return ok_; }
  Eigen::Vector2d operator()(double bx, double by) const {
    const Eigen::Vector3d p = h_ * Eigen::Vector3d(bx - centre_.x(), by - centre_.y(), 1.0);
    return mean_ + spread_ * p.head<2>() / p.z();
  }

 private:
  Eigen::Matrix3d h_ = Eigen::Matrix3d::Identity();
  Eigen::Vector2d centre_ = Eigen::Vector2d::Zero(), mean_ = Eigen::Vector2d::Zero();
  double spread_ = 1;
  bool ok_ = false;
};

// The probit of a black fraction within (0.04, 0.96): a rational approximation of the normal
// quantile in the central region (Acklam's form, relative error below 1.2e-9), where
// InverseNormal's Newton steps cost four erfc calls for each of a chessboard's ramp pixels.
double CentralProbit(double p) {
  const double q = p - 0.5, r = q * q;
  const double a[6] = {-3.969683028665376e+01, 2.209460984245205e+02,  -2.759285104469687e+02,
                       1.383577518672690e+02,  -3.066479806614716e+01, 2.506628277459239e+00};
  const double b[5] = {-5.447609879822406e+01, 1.615858368580409e+02, -1.556989798598866e+02,
                       6.680131188771972e+01, -1.328068155288572e+01};
  return (((((a[0] * r + a[1]) * r + a[2]) * r + a[3]) * r + a[4]) * r + a[5]) * q /
         (((((b[0] * r + b[1]) * r + b[2]) * r + b[3]) * r + b[4]) * r + 1.0);
}

// One of the two edges through a corner, in the frame of its image direction at the corner:
// across = b0 + b1 t + b2 t² with t the distance along it in squares.
struct SaddleEdge {
  Eigen::Vector2d along, normal;
  double px_per_square = 0;
  double b0_se = 0;  // the standard error of its offset at the corner, px
  Eigen::Vector3d b = Eigen::Vector3d::Zero();
  Eigen::Vector2d Point(const Eigen::Vector2d& start, double al) const {
    const double t = al / px_per_square;
    return start + al * along + (b[0] + t * (b[1] + t * b[2])) * normal;
  }
  Eigen::Vector2d Tangent(double al) const {
    const double t = al / px_per_square;
    return (along + ((b[1] + 2 * t * b[2]) / px_per_square) * normal).normalized();
  }
};

// The mean of three samples a level is read from: along the half-edge at 0.3, 0.5 and 0.7 of
// its usable length `reach` (in squares), `depth` squares into the square beside it.
std::optional<double> SquareLevel(const cv::Mat& gray, const NearMap& map,
                                  const Eigen::Vector2d& b0, const Eigen::Vector2d& dir,
                                  const Eigen::Vector2d& side, double depth, double reach) {
  double sum = 0;
  for (double t : {0.3, 0.5, 0.7}) {
    const Eigen::Vector2d b = b0 + (t * reach / 0.9) * dir + depth * side;
    const Eigen::Vector2d p = map(b.x(), b.y());
    const auto v = Sample(gray, p.x(), p.y());
    if (!v) return std::nullopt;
    sum += *v;
  }
  return sum / 3.0;
}

// How far along the half-edge (in squares, up to 0.9) the two squares beside it still differ as
// they do near the corner: OpenCV's own board has outer squares half as wide, and a frame or an
// image circle cuts others short. Read a quarter of a square (at most white_depth) to each side,
// every 0.1 square; 0 where even the start shows no contrast.
double UsableReach(const cv::Mat& gray, const NearMap& map, const Eigen::Vector2d& b0,
                   const Eigen::Vector2d& dir, const Eigen::Vector2d& side, double full_scale,
                   double white_depth) {
  const double depth = std::min(0.25, white_depth);
  const auto contrast = [&](double t) -> std::optional<double> {
    const Eigen::Vector2d l = b0 + t * dir + depth * side, r = b0 + t * dir - depth * side;
    const Eigen::Vector2d pl = map(l.x(), l.y()), pr = map(r.x(), r.y());
    const auto vl = Sample(gray, pl.x(), pl.y()), vr = Sample(gray, pr.x(), pr.y());
    if (!vl || !vr) return std::nullopt;
    return *vl - *vr;
  };
  const auto near = contrast(0.2);
  if (!near || std::abs(*near) < 0.05 * full_scale) return 0.0;
  for (int k = 3; k <= 9; ++k) {
    const auto c = contrast(0.1 * k);
    if (!c || *c * *near < 0.25 * *near * *near) return 0.1 * (k - 1);
  }
  return 0.9;
}

// The ramp pixels of one edge, as the regression takes them.
struct SaddleSamples {
  std::vector<double> t, across, polarity, probit;
};

struct EdgeRows {
  Eigen::Matrix<double, 5, 1> c = Eigen::Matrix<double, 5, 1>::Zero();  // c2 = 0 for a line
  double beta = 0, b0_se = 0;
  double curvature_t = 0;  // c2 over its standard error, with the quadratic
  bool ok = false;
};

// y = polarity·probit = β (across − w(t)) + β δ polarity, w = b0 + b1 t (+ b2 t²), weighted by
// the normal density at the probit (corner_refinement.cc, EdgeRegression, for the model).
// The normal equations of all five columns (1, t, t², across, polarity), accumulated once over
// the rows: the line's are the same without the t² column. No matrix of the rows is built (a
// QR of them, twice per fit, was most of the chessboard's refinement time).
struct EdgeSums {
  Eigen::Matrix<double, 5, 5> ata = Eigen::Matrix<double, 5, 5>::Zero();
  Eigen::Matrix<double, 5, 1> aty = Eigen::Matrix<double, 5, 1>::Zero();
  double yty = 0;
  int rows = 0;
};

EdgeSums SumEdge(const SaddleSamples& s, const std::vector<int>& rows) {
  EdgeSums sums;
  for (int i : rows) {
    const double w = std::exp(-0.5 * s.probit[i] * s.probit[i]);
    const Eigen::Matrix<double, 5, 1> row(w, w * s.t[i], w * s.t[i] * s.t[i], w * s.across[i],
                                          w * s.polarity[i]);
    const double y = w * s.polarity[i] * s.probit[i];
    sums.ata.noalias() += row * row.transpose();
    sums.aty.noalias() += y * row;
    sums.yty += y * y;
  }
  sums.rows = static_cast<int>(rows.size());
  return sums;
}

EdgeRows SolveEdge(const EdgeSums& sums, bool quadratic) {
  EdgeRows out;
  const int n = quadratic ? 5 : 4;
  if (sums.rows < 12) return out;
  using Small = Eigen::MatrixXd;
  using SmallVector = Eigen::VectorXd;
  const std::vector<int> use =
      quadratic ? std::vector<int>{0, 1, 2, 3, 4} : std::vector<int>{0, 1, 3, 4};
  const Small ata = sums.ata(use, use);
  const SmallVector aty = sums.aty(use);
  const Eigen::LDLT<Small> normal(ata);
  if (normal.info() != Eigen::Success) return out;
  const SmallVector c = normal.solve(aty);
  if (!c.allFinite()) return out;
  out.c << c[0], c[1], quadratic ? c[2] : 0.0, c[n - 2], c[n - 1];
  out.beta = out.c[3];
  // The edge's place at the corner, b0 = −c0/β: its standard error from the residuals.
  const double residual2 = std::max(0.0, sums.yty - 2 * c.dot(aty) + c.dot(ata * c));
  const double s2 = residual2 / static_cast<double>(sums.rows - n);
  const Small cov = s2 * normal.solve(Small::Identity(n, n));
  out.b0_se = std::sqrt(std::max(0.0, cov(0, 0))) / std::abs(out.beta);
  if (quadratic) out.curvature_t = std::abs(c[2]) / std::sqrt(std::max(1e-300, cov(2, 2)));
  out.ok = out.beta > 0.1;  // an edge sharper than σ = 10 px, rising towards black
  return out;
}

// The quadratic where its curvature is significant (a fisheye's), else the line: the curvature
// is nearly collinear with the place at the corner, and fitting it where there is none costs
// that place twice its noise.
EdgeRows SolveEdge(const EdgeSums& sums) {
  const EdgeRows bent = SolveEdge(sums, true);
  if (!bent.ok || bent.curvature_t >= 3.0) return bent;
  return SolveEdge(sums, false);
}

// The grid's line through the corner in the edge's frame: a parabola across = q0 + q1 t + q2 t²
// (t along, in squares) through the grid's corners on it, which lie on the edge, at least three
// (nullopt with fewer). Its curvature, taken as given, leaves the fit a line, as precise as on a
// pinhole lens; it also guides the band of pixels where a fisheye bends the edge away from the
// neighbours' homography.
std::optional<Eigen::Vector3d> LineParabola(const std::vector<Eigen::Vector2d>& line,
                                            const Eigen::Vector2d& start, const SaddleEdge& edge) {
  if (line.size() < 3) return std::nullopt;
  Eigen::MatrixXd a(line.size(), 3);
  Eigen::VectorXd b(line.size());
  for (size_t i = 0; i < line.size(); ++i) {
    const Eigen::Vector2d d = line[i] - start;
    const double t = d.dot(edge.along) / edge.px_per_square;
    a.row(static_cast<Eigen::Index>(i)) << 1, t, t * t;
    b[static_cast<Eigen::Index>(i)] = d.dot(edge.normal);
  }
  return Eigen::Vector3d(a.colPivHouseholderQr().solve(b));
}

// Each half-edge's usable length (in squares), its black and white levels, and which side of
// the edge (along `normal`) its black square is.
struct HalfEdges {
  double black[2], white[2], polarity[2], usable[2];
};

std::optional<HalfEdges> MeasureHalfEdges(const cv::Mat& gray, double full_scale,
                                          const NearMap& map, const Eigen::Vector2d& b0,
                                          const Eigen::Vector2d& dir, const Eigen::Vector2d& side,
                                          const Eigen::Vector2d& m0, const Eigen::Vector2d& normal,
                                          double white_depth) {
  HalfEdges e;
  for (int h = 0; h < 2; ++h) {
    const Eigen::Vector2d d = h == 0 ? dir : Eigen::Vector2d(-dir);
    e.usable[h] = UsableReach(gray, map, b0, d, side, full_scale, white_depth);
    if (e.usable[h] < 0.3) return std::nullopt;
    const auto l = SquareLevel(gray, map, b0, d, side, white_depth, e.usable[h]);
    const auto r = SquareLevel(gray, map, b0, d, -side, white_depth, e.usable[h]);
    if (!l || !r || std::abs(*l - *r) < 0.05 * full_scale) return std::nullopt;
    // Black at the black square's centre (a ChArUco marker sits in the white one).
    const auto dark =
        SquareLevel(gray, map, b0, d, *l < *r ? side : Eigen::Vector2d(-side), 0.5, e.usable[h]);
    if (!dark) return std::nullopt;
    e.black[h] = *dark;
    e.white[h] = std::max(*l, *r);
    if (e.white[h] - e.black[h] < 0.05 * full_scale) return std::nullopt;
    const Eigen::Vector2d bs = b0 + 0.5 * d + (*l < *r ? 0.5 : -0.5) * side;
    e.polarity[h] = (map(bs.x(), bs.y()) - m0).dot(normal) > 0 ? 1.0 : -1.0;
  }
  return e;
}

// The ramp pixels of the band around `band` (across as a function of along, px) over the
// stretch each side, into `s`.
template <typename Band>
void SampleBand(const cv::Mat& gray, const Eigen::Vector2d& start, const SaddleEdge& edge,
                const Band& band, const double (&stretch)[2], double t_min, double search,
                const HalfEdges& e, SaddleSamples* s) {
  // Step along the edge's major image axis; at each step only the pixels of the band's width
  // across it (the exact tests below decide).
  const int major = std::abs(edge.along.x()) >= std::abs(edge.along.y()) ? 0 : 1;
  const double am = edge.along[major];
  const auto curve = [&](double al) {
    return Eigen::Vector2d(start + al * edge.along + band(al) * edge.normal);
  };
  const Eigen::Vector2d end_a = curve(stretch[0]), end_b = curve(-stretch[1]);
  const int m0i = static_cast<int>(std::floor(std::min(end_a[major], end_b[major]))) - 1,
            m1i = static_cast<int>(std::ceil(std::max(end_a[major], end_b[major]))) + 1;
  const int size[2] = {gray.cols, gray.rows};
  const double half_width = search / std::abs(am) + 1.0;
  for (int m = std::max(0, m0i); m <= std::min(size[major] - 1, m1i); ++m) {
    double al = (m - start[major]) / am;
    for (int it = 0; it < 2; ++it) al -= (curve(al)[major] - m) / am;
    const double centre = curve(al)[1 - major];
    const int n0 = std::max(0, static_cast<int>(std::floor(centre - half_width))),
              n1 = std::min(size[1 - major] - 1, static_cast<int>(std::ceil(centre + half_width)));
    for (int n = n0; n <= n1; ++n) {
      const int xx = major == 0 ? m : n, yy = major == 0 ? n : m;
      const Eigen::Vector2d d = Eigen::Vector2d(xx, yy) - start;
      const double al = d.dot(edge.along), ac = d.dot(edge.normal);
      const int h = al >= 0 ? 0 : 1;
      if (std::abs(al) < t_min || std::abs(al) > stretch[h]) continue;
      if (std::abs(ac - band(al)) > search) continue;
      const double frac = (e.white[h] - Pixel(gray, xx, yy)) / (e.white[h] - e.black[h]);
      if (!(frac > 0.04 && frac < 0.96)) continue;
      s->t.push_back(al / edge.px_per_square);
      s->across.push_back(ac);
      s->polarity.push_back(e.polarity[h]);
      s->probit.push_back(CentralProbit(frac));
    }
  }
}

std::optional<SaddleEdge> FitSaddleEdge(const cv::Mat& gray, double full_scale, const NearMap& map,
                                        const Eigen::Vector2d& b0, const Eigen::Vector2d& start,
                                        const Eigen::Vector2d& dir, double white_depth,
                                        const std::vector<Eigen::Vector2d>& line) {
  const Eigen::Vector2d side(-dir.y(), dir.x());
  const Eigen::Vector2d m0 = map(b0.x(), b0.y());
  const Eigen::Vector2d pa = map(b0.x() + dir.x(), b0.y() + dir.y()),
                        pb = map(b0.x() - dir.x(), b0.y() - dir.y());
  SaddleEdge edge;
  edge.along = (pa - pb).normalized();
  edge.normal = Eigen::Vector2d(-edge.along.y(), edge.along.x());
  const double reach[2] = {(pa - m0).norm(), (pb - m0).norm()};  // +dir, −dir
  edge.px_per_square = 0.5 * (reach[0] + reach[1]);
  if (!(std::min(reach[0], reach[1]) > 8.0 && edge.px_per_square < 1e4)) return std::nullopt;
  // The map's own curve along the edge, to select the band of pixels by.
  Eigen::MatrixXd qa(9, 3);
  Eigen::VectorXd qw(9);
  for (int i = 0; i < 9; ++i) {
    const double t = -0.9 + 0.225 * i;
    const Eigen::Vector2d m = map(b0.x() + t * dir.x(), b0.y() + t * dir.y()) - m0;
    const double al = m.dot(edge.along);
    qa.row(i) << 1, al, al * al;
    qw[i] = m.dot(edge.normal);
  }
  const Eigen::Vector3d q = qa.colPivHouseholderQr().solve(qw);
  const std::optional<Eigen::Vector3d> parabola = LineParabola(line, start, edge);
  const auto band = [&](double al) {
    if (!parabola) return q[1] * al + q[2] * al * al;
    const double t = al / edge.px_per_square;
    return (*parabola)[0] + t * ((*parabola)[1] + t * (*parabola)[2]);
  };
  // The band across the edge, and the stretch along it clear of the other edge's band: the
  // two cross at an angle θ (steep under tilt), so that stretch begins (search + 1.5 px) / sin θ
  // from the corner, and ends as far short of the next corner, or 36 px beyond its start, where
  // a quadratic still follows a fisheye's bend.
  const Eigen::Vector2d span =
      map(b0.x() + side.x(), b0.y() + side.y()) - map(b0.x() - side.x(), b0.y() - side.y());
  const Eigen::Vector2d other = span.normalized();
  const double sine = std::abs(edge.along.x() * other.y() - edge.along.y() * other.x());
  // Squares seen edge-on (their height across the other edge under 6 px) are left alone.
  if (!(sine > 0.2 && std::min(reach[0], reach[1]) * sine > 6.0)) return std::nullopt;
  // The band is at most half the white strip beside the edge (2·white_depth squares, clear of a
  // ChArUco marker; the whole square on a chessboard), which spans span/2 · sine px across it.
  const double strip = white_depth * span.norm() * sine;
  if (strip < kMinStrip) return std::nullopt;
  const double search =
      std::min(std::clamp(0.12 * edge.px_per_square, 1.5, 5.0), std::max(1.0, 0.5 * strip));
  const double t_min = (search + 1.5) / sine;
  const std::optional<HalfEdges> halves =
      MeasureHalfEdges(gray, full_scale, map, b0, dir, side, m0, edge.normal, white_depth);
  if (!halves) return std::nullopt;
  const double(&polarity)[2] = halves->polarity;
  const double(&usable)[2] = halves->usable;
  if (polarity[0] == polarity[1]) return std::nullopt;  // not a chessboard's crossing
  SaddleSamples s;
  // The pixels to look at: around the band's curve over the stretch used (a fisheye's row can
  // bend so far that both neighbours lie to one side of the corner, so not between them).
  double stretch[2];
  for (int h = 0; h < 2; ++h) {
    const double end = usable[h] >= 0.9 ? reach[h] - t_min : usable[h] * reach[h] - 2.0;
    stretch[h] = std::min(end, t_min + 36.0);
    if (stretch[h] < t_min + 3.0) return std::nullopt;
  }
  SampleBand(gray, start, edge, band, stretch, t_min, search, *halves, &s);
  const bool bent = parabola.has_value();
  const double bend = bent ? (*parabola)[2] : 0.0;
  for (size_t i = 0; i < s.t.size(); ++i) s.across[i] -= bend * s.t[i] * s.t[i];
  const auto solve = [&](const std::vector<int>& rows) {
    const EdgeSums sums = SumEdge(s, rows);
    return bent ? SolveEdge(sums, false) : SolveEdge(sums);
  };
  std::vector<int> rows(s.t.size());
  for (size_t i = 0; i < rows.size(); ++i) rows[i] = static_cast<int>(i);
  EdgeRows fit = solve(rows);
  if (!fit.ok) return std::nullopt;
  // Once more without the pixels the first fit does not explain (a marker's edge, a spike).
  std::vector<double> res(rows.size());
  for (size_t i = 0; i < rows.size(); ++i) {
    const Eigen::Matrix<double, 5, 1>& c = fit.c;
    const double predicted = (s.polarity[i] * s.probit[i] - c[0] - c[1] * s.t[i] -
                              c[2] * s.t[i] * s.t[i] - c[4] * s.polarity[i]) /
                             fit.beta;
    res[i] = std::abs(s.across[i] - predicted);
  }
  const double limit = std::max(0.1, 3.0 * kMadToSigma * UpperMedian(res));
  std::vector<int> keep;
  bool seen[2] = {false, false};
  for (int i : rows) {
    if (res[i] > limit) continue;
    keep.push_back(i);
    seen[s.polarity[i] > 0 ? 0 : 1] = true;
  }
  if (!seen[0] || !seen[1]) return std::nullopt;
  fit = solve(keep);
  // An edge placed to worse than a quarter pixel (a sliver of a square, the image circle's
  // edge, blur that swamps it) gives no corner: 1 % of edges on a real fisheye set.
  if (!fit.ok || fit.b0_se > 0.25) return std::nullopt;
  edge.b << -fit.c[0] / fit.beta, -fit.c[1] / fit.beta, bent ? bend : -fit.c[2] / fit.beta;
  edge.b0_se = fit.b0_se;
  return edge;
}

}  // namespace

std::optional<Eigen::Vector2d> RefineSaddle(const cv::Mat& gray, double full_scale,
                                            const SaddleGrid& grid, int r, int c,
                                            double white_depth) {
  if (!grid(r, c)) return std::nullopt;
  const NearMap map(grid, r, c);
  if (!map.ok()) return std::nullopt;
  const Eigen::Vector2d start = *grid(r, c), b0(c, r);
  SaddleEdge edges[2];
  for (int e = 0; e < 2; ++e) {
    // The grid's corners on this edge's line, two each side at most.
    std::vector<Eigen::Vector2d> line = {start};
    for (int k = -2; k <= 2; ++k) {
      const int rr = e == 0 ? r : r + k, cc = e == 0 ? c + k : c;
      if (k != 0 && rr >= 0 && cc >= 0 && rr < grid.rows && cc < grid.cols && grid(rr, cc))
        line.push_back(*grid(rr, cc));
    }
    const auto fit =
        FitSaddleEdge(gray, full_scale, map, b0, start,
                      e == 0 ? Eigen::Vector2d(1, 0) : Eigen::Vector2d(0, 1), white_depth, line);
    if (!fit) return std::nullopt;
    edges[e] = *fit;
  }
  // Where the two curves meet: intersect their tangents, take the tangents there, repeat.
  double a0 = 0, a1 = 0;
  Eigen::Vector2d x = start;
  for (int it = 0; it < 6; ++it) {
    const Eigen::Vector2d p0 = edges[0].Point(start, a0), d0 = edges[0].Tangent(a0);
    const Eigen::Vector2d p1 = edges[1].Point(start, a1), d1 = edges[1].Tangent(a1);
    Eigen::Matrix2d m;
    m << d0, -d1;
    if (std::abs(m.determinant()) < 1e-3) return std::nullopt;
    x = p0 + (m.inverse() * (p1 - p0))[0] * d0;
    a0 = (x - start).dot(edges[0].along);
    a1 = (x - start).dot(edges[1].along);
  }
  const double square = std::min(edges[0].px_per_square, edges[1].px_per_square);
  if (!x.allFinite() || (x - start).norm() > std::max(2.0, 0.04 * square)) return std::nullopt;
  // The corner's own standard error, from its edges' offsets: a steep crossing multiplies them
  // by 1 / sin θ. Beyond 0.2 px the fit is not to be trusted (a fisheye's sheared squares at
  // the image circle: one such corner was 1.65 px off; 0.02–0.04 px is typical).
  const Eigen::Vector2d d0 = edges[0].Tangent(a0), d1 = edges[1].Tangent(a1);
  const double sine = std::abs(d0.x() * d1.y() - d0.y() * d1.x());
  if (!(std::hypot(edges[0].b0_se, edges[1].b0_se) <= 0.2 * sine)) return std::nullopt;
  return x;
}

void RefineSaddles(const cv::Mat& gray, double full_scale, double white_depth, SaddleGrid* grid,
                   std::vector<bool>* refined) {
  refined->assign(grid->at.size(), false);
  for (int pass = 0; pass < 2; ++pass) {
    SaddleGrid next = *grid;
    for (int r = 0; r < grid->rows; ++r) {
      for (int c = 0; c < grid->cols; ++c) {
        if (const auto x = RefineSaddle(gray, full_scale, *grid, r, c, white_depth)) {
          next.at[r * grid->cols + c] = *x;
          (*refined)[r * grid->cols + c] = true;
        }
      }
    }
    *grid = next;
  }
}

}  // namespace orthocal::detect::internal
