#include "orthocal/calib/calibration.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <set>
#include <sstream>

#include <Eigen/Dense>

#include "orthocal/calib/observations.h"
#include "orthocal/core/error.h"
#include "orthocal/core/exponent_set.h"
#include "orthocal/core/lattice.h"

namespace orthocal::calib {
namespace {

// Observations of one component: inputs, measured values, the leave-out group of each row (a
// board corner), and where each row came from, for outlier reports.
struct Observations {
  std::vector<std::array<double, 3>> x;
  std::vector<double> z;
  std::vector<int> group;
  std::vector<int> capture, tag, corner;

  void Add(const std::array<double, 3>& xi, double zi, int g, int cap, int t, int k) {
    x.push_back(xi);
    z.push_back(zi);
    group.push_back(g);
    capture.push_back(cap);
    tag.push_back(t);
    corner.push_back(k);
  }
  int size() const { return static_cast<int>(z.size()); }
};

Eigen::MatrixXd InputMatrix(const Observations& o, const std::vector<int>& rows, int dims) {
  Eigen::MatrixXd x(static_cast<Eigen::Index>(rows.size()), dims);
  for (size_t r = 0; r < rows.size(); ++r) {
    for (int j = 0; j < dims; ++j) x(static_cast<Eigen::Index>(r), j) = o.x[rows[r]][j];
  }
  return x;
}

// Leave-one-group-out residuals in closed form: for the rows G of a group, (I − H_GG)⁻¹ e_G with
// H = U Uᵀ / (q + n) in the fit's orthonormal basis. Infinite where I − H_GG is singular.
// `variance`, if given, receives diag (I − H_GG)⁻¹: each residual's variance in units of σ²
// (large where leaving the group out means extrapolating to it).
Eigen::VectorXd GroupLoo(const PolynomialFit& fit, const Eigen::MatrixXd& x,
                         const std::vector<int>& groups, Eigen::VectorXd* variance = nullptr) {
  const Eigen::MatrixXd u = fit.basis().EvaluateRows(x);
  const double denominator = fit.q() + static_cast<double>(x.rows());
  const Eigen::VectorXd e = fit.residuals().col(0);
  std::map<int, std::vector<int>> members;
  for (size_t i = 0; i < groups.size(); ++i) members[groups[i]].push_back(static_cast<int>(i));
  Eigen::VectorXd loo(e.size());
  if (variance) variance->resize(e.size());
  for (const auto& [g, rows] : members) {
    const int k = static_cast<int>(rows.size());
    Eigen::MatrixXd a = Eigen::MatrixXd::Identity(k, k);
    Eigen::VectorXd eg(k);
    for (int i = 0; i < k; ++i) {
      eg[i] = e[rows[i]];
      for (int j = 0; j < k; ++j) a(i, j) -= u.row(rows[i]).dot(u.row(rows[j])) / denominator;
    }
    const Eigen::FullPivLU<Eigen::MatrixXd> lu(a);
    Eigen::VectorXd r;
    if (lu.rank() < k || lu.rcond() < 1e-10) {
      r = Eigen::VectorXd::Constant(k, std::numeric_limits<double>::infinity());
    } else {
      r = lu.solve(eg);
    }
    for (int i = 0; i < k; ++i) loo[rows[i]] = r[i];
    if (variance) {
      const Eigen::MatrixXd inv =
          lu.rank() < k ? Eigen::MatrixXd::Constant(k, k, std::numeric_limits<double>::infinity())
                        : Eigen::MatrixXd(lu.inverse());
      for (int i = 0; i < k; ++i) (*variance)[rows[i]] = inv(i, i);
    }
  }
  return loo;
}

// 1.4826 × the median absolute value (the upper median for an even count): the outlier test's σ.
double RobustSigma(const Eigen::VectorXd& z) {
  std::vector<double> a(z.data(), z.data() + z.size());
  for (double& v : a) v = std::abs(v);
  std::nth_element(a.begin(), a.begin() + a.size() / 2, a.end());
  return 1.4826 * a[a.size() / 2];
}

double Rms(const Eigen::VectorXd& v) {
  return v.size() ? std::sqrt(v.squaredNorm() / v.size()) : 0.0;
}

struct Trial {
  std::optional<PolynomialFit> fit;
  Eigen::VectorXd loo;         // leave-one-tag-out
  Eigen::VectorXd corner_loo;  // leave-one-corner-out
  Eigen::VectorXd corner_z;    // the same over its standard deviation in units of σ
  double loo_rms = std::numeric_limits<double>::infinity();
  std::string error;
};

Trial FitWith(const std::vector<int>& degrees, int board_total, const Observations& o,
              const std::vector<int>& rows, int dims, const std::vector<std::string>& input_names,
              const std::string& name, double q) {
  Trial t;
  const Eigen::MatrixXd x = InputMatrix(o, rows, dims);
  Eigen::MatrixXd z(static_cast<Eigen::Index>(rows.size()), 1);
  std::vector<int> groups(rows.size());
  for (size_t r = 0; r < rows.size(); ++r) {
    z(static_cast<Eigen::Index>(r), 0) = o.z[rows[r]];
    groups[r] = o.group[rows[r]];
  }
  FitOptions options;
  options.q = q;
  options.input_names = input_names;
  options.output_names = {name};
  try {
    t.fit = PolynomialFit::Fit(ComponentExponents(degrees, board_total), x, z, options);
  } catch (const InputError& e) {
    t.error = e.what();
    return t;
  }
  t.loo = GroupLoo(*t.fit, x, groups);
  t.loo_rms = Rms(t.loo);
  // Per corner (all its observations): what the outlier test uses. Leaving out a whole tag
  // extrapolates to the board's own corners, which would look like outliers there.
  std::vector<int> corners(rows.size());
  for (size_t r = 0; r < rows.size(); ++r) {
    const int i = rows[r];
    corners[r] = o.tag[i] >= 0 ? o.tag[i] * 4 + o.corner[i] : -1 - o.group[i];
  }
  Eigen::VectorXd variance;
  t.corner_loo = GroupLoo(*t.fit, x, corners, &variance);
  // Studentised: the residual over its own spread, so that a corner the others extrapolate to
  // is judged by what extrapolation allows.
  t.corner_z = t.corner_loo.array() / variance.array().sqrt();
  return t;
}

// Terms over the first two axes alone.
int BoardTerms(const std::vector<int>& d, int board_total) {
  return board_total < 0 ? (d[0] + 1) * (d[1] + 1) : (board_total + 1) * (board_total + 2) / 2;
}

// The size of ComponentExponents(d, board_total), counted rather than built.
int Terms(const std::vector<int>& d, int board_total = -1) {
  int m = BoardTerms(d, board_total);
  for (size_t i = 2; i < d.size(); ++i) m *= d[i] + 1;
  return m;
}

struct ComponentSpec {
  std::string name, unit;
  std::vector<std::string> input_names;
  int dims = 3;
  std::vector<int> min_degree, max_degree;  // per axis, for auto
  bool try_board_total = false;             // auto also tries total-degree sets over the board axes
};

// Fits one component: the degree search (or the explicit degrees), then outlier rounds.
FittedComponent FitComponent(const ComponentSpec& spec, const Observations& o,
                             const CalibrationOptions& options,
                             const std::optional<std::vector<int>>& explicit_degrees,
                             const detect::ManifestDetection& detections,
                             std::vector<Outlier>* outliers) {
  std::vector<int> all_rows(o.size());
  for (int i = 0; i < o.size(); ++i) all_rows[i] = i;
  std::vector<int> rows = all_rows;  // those in the fit
  const int groups = static_cast<int>(std::set<int>(o.group.begin(), o.group.end()).size());
  std::set<std::pair<double, double>> board_points;
  std::set<std::array<double, 3>> nodes;
  for (const auto& x : o.x) {
    board_points.insert({x[0], x[1]});
    nodes.insert(x);
  }
  // Enough points: at most half as many terms as distinct nodes, and as board (or pixel) points
  // for the terms over the first two axes, so that leaving a tag out stays meaningful.
  auto supported = [&](const std::vector<int>& d, int total) {
    return Terms(d, total) <= std::max<int>(1, static_cast<int>(nodes.size()) / 2) &&
           BoardTerms(d, total) <= std::max<int>(1, static_cast<int>(board_points.size()) / 2);
  };
  FittedComponent out;
  out.name = spec.name;
  out.unit = spec.unit;
  if (explicit_degrees && static_cast<int>(explicit_degrees->size()) != spec.dims) {
    throw InputError(spec.name + ": " + std::to_string(explicit_degrees->size()) +
                     " degrees given for " + std::to_string(spec.dims) + " inputs; give S1,S2,S3");
  }
  // The degree search on the rows `use`: coordinate search over tensor sets from the diagonal,
  // then (where asked) total-degree sets over the board axes, keeping every trial.
  auto search = [&](const std::vector<int>& use, std::vector<int>* degrees, int* board_total) {
    out.trials.clear();
    std::map<std::pair<std::vector<int>, int>, double> tried;
    auto evaluate = [&](const std::vector<int>& d, int total) {
      const auto key = std::make_pair(d, total);
      const auto it = tried.find(key);
      if (it != tried.end()) return it->second;
      double loo = std::numeric_limits<double>::infinity();
      if (supported(d, total)) {
        loo = FitWith(d, total, o, use, spec.dims, spec.input_names, spec.name, options.q).loo_rms;
      }
      tried[key] = loo;
      if (std::isfinite(loo)) out.trials.push_back({d, Terms(d, total), loo, total});
      return loo;
    };
    std::vector<int> best = spec.min_degree;
    int best_total = -1;
    double best_loo = evaluate(best, -1);
    const int diagonal = std::min(spec.max_degree[0], spec.max_degree[1]);
    for (int s = std::max(spec.min_degree[0], 1); s <= diagonal; ++s) {
      std::vector<int> d = spec.min_degree;
      d[0] = d[1] = s;
      const double loo = evaluate(d, -1);
      if (loo < best_loo) best_loo = loo, best = d;
    }
    for (int round = 0; round < 3; ++round) {
      const std::vector<int> start = best;
      for (int axis = 0; axis < spec.dims; ++axis) {
        for (int s = spec.min_degree[axis]; s <= spec.max_degree[axis]; ++s) {
          std::vector<int> d = best;
          d[axis] = s;
          const double loo = evaluate(d, -1);
          if (loo < best_loo) best_loo = loo, best = d;
        }
      }
      if (best == start) break;
    }
    if (spec.try_board_total && spec.dims == 3) {
      // x^i y^j l^k with i + j ≤ t and k ≤ the level degree: no x^t·y^t corner terms, which a
      // lens does not need and which extrapolate worst.
      const int level_degree = best[2];
      for (int t = std::max(spec.min_degree[0], 2); t <= diagonal; ++t) {
        for (int l = std::max(0, level_degree - 1);
             l <= std::min(spec.max_degree[2], level_degree + 1); ++l) {
          const std::vector<int> d = {t, t, l};
          const double loo = evaluate(d, t);
          if (loo < best_loo) best_loo = loo, best = d, best_total = t;
        }
      }
    }
    if (!std::isfinite(best_loo)) {
      throw InputError(spec.name + ": too few points to fit even the lowest degrees (" +
                       std::to_string(o.size()) + " observations on " + std::to_string(groups) +
                       " tags)");
    }
    // The fewest terms within 1 % of the best error.
    for (const auto& [key, loo] : tried) {
      if (loo <= 1.01 * best_loo && Terms(key.first, key.second) < Terms(best, best_total)) {
        best = key.first;
        best_total = key.second;
      }
    }
    *degrees = best;
    *board_total = best_total;
    std::sort(out.trials.begin(), out.trials.end(), [](const DegreeTrial& a, const DegreeTrial& b) {
      return a.terms < b.terms || (a.terms == b.terms && std::tie(a.degrees, a.board_total) <
                                                             std::tie(b.degrees, b.board_total));
    });
  };
  // The fit with these degrees on every row, then outlier rounds: far beyond the robust spread of
  // the studentised leave-one-corner-out residuals.
  std::vector<Outlier> found;
  std::vector<int> found_rows;  // their rows, in step
  auto fit_excluding_outliers = [&](const std::vector<int>& degrees, int board_total) {
    found.clear();
    found_rows.clear();
    rows = all_rows;
    Trial t =
        FitWith(degrees, board_total, o, rows, spec.dims, spec.input_names, spec.name, options.q);
    if (!t.fit) {
      throw InputError(std::string(explicit_degrees ? "degrees " : "") +
                       DegreesLabel(degrees, board_total) + " for " + spec.name +
                       ": the lattice cannot support it (" + t.error + ")");
    }
    for (int round = 0; round < 3 && options.outlier_sigma > 0; ++round) {
      const double sigma = RobustSigma(t.corner_z);
      if (!(sigma > 0)) break;
      std::vector<int> keep;
      std::vector<Outlier> round_found;
      std::vector<int> round_rows;
      for (size_t r = 0; r < rows.size(); ++r) {
        const double e = t.corner_loo[static_cast<Eigen::Index>(r)];
        if (std::abs(t.corner_z[static_cast<Eigen::Index>(r)]) > options.outlier_sigma * sigma) {
          const int i = rows[r];
          Outlier x;
          x.component = spec.name;
          x.image = o.capture[i] >= 0 ? detections.captures[o.capture[i]].image : "";
          x.tag_id = o.tag[i];
          x.corner = o.corner[i];
          x.board_x = o.x[i][0], x.board_y = o.x[i][1], x.level = o.x[i][2];
          x.loo_residual = e;
          // The robust spread of this residual: σ_robust × its own standard-deviation factor.
          x.sigma = sigma * e / t.corner_z[static_cast<Eigen::Index>(r)];
          round_found.push_back(x);
          round_rows.push_back(i);
        } else {
          keep.push_back(rows[r]);
        }
      }
      if (keep.size() == rows.size()) break;
      Trial again =
          FitWith(degrees, board_total, o, keep, spec.dims, spec.input_names, spec.name, options.q);
      if (!again.fit) break;  // the degrees need the excluded points: keep them
      found.insert(found.end(), round_found.begin(), round_found.end());
      found_rows.insert(found_rows.end(), round_rows.begin(), round_rows.end());
      rows = keep;
      t = std::move(again);
    }
    // A gross outlier bends the fit around it, so that its neighbours, left out, look like
    // outliers too. Without it, they fit: an excluded observation whose prediction residual from
    // the final fit is within the threshold (over its own spread, 1 + its leverage) is taken
    // back, and the fit made again.
    for (int pass = 0; pass < 2 && !found.empty(); ++pass) {
      const double sigma = RobustSigma(t.corner_z);
      std::vector<int> out_rows;
      std::set<int> in(rows.begin(), rows.end());
      for (int r : all_rows) {
        if (!in.count(r)) out_rows.push_back(r);
      }
      const Eigen::MatrixXd x = InputMatrix(o, out_rows, spec.dims);
      const Eigen::MatrixXd predicted = t.fit->Predict(x);
      const Eigen::MatrixXd u = t.fit->basis().EvaluateRows(x);
      const double denominator = t.fit->q() + static_cast<double>(rows.size());
      std::vector<int> back;
      for (size_t k = 0; k < out_rows.size(); ++k) {
        const double e = o.z[out_rows[k]] - predicted(static_cast<Eigen::Index>(k), 0);
        const double spread =
            std::sqrt(1.0 + u.row(static_cast<Eigen::Index>(k)).squaredNorm() / denominator);
        if (std::abs(e) / spread <= options.outlier_sigma * sigma) back.push_back(out_rows[k]);
      }
      if (back.empty()) break;
      std::vector<int> keep = rows;
      keep.insert(keep.end(), back.begin(), back.end());
      std::sort(keep.begin(), keep.end());
      Trial again =
          FitWith(degrees, board_total, o, keep, spec.dims, spec.input_names, spec.name, options.q);
      if (!again.fit) break;
      const std::set<int> taken(back.begin(), back.end());
      std::vector<Outlier> still;
      for (size_t k = 0; k < found.size(); ++k) {
        if (!taken.count(found_rows[k])) still.push_back(found[k]);
      }
      std::vector<int> still_rows;
      for (int r : found_rows) {
        if (!taken.count(r)) still_rows.push_back(r);
      }
      found = std::move(still);
      found_rows = std::move(still_rows);
      rows = keep;
      t = std::move(again);
    }
    return t;
  };
  std::vector<int> degrees;
  int board_total = -1;
  if (explicit_degrees) {
    degrees = *explicit_degrees;
  } else {
    search(all_rows, &degrees, &board_total);
  }
  Trial t = fit_excluding_outliers(degrees, board_total);
  // Outliers bias the degree search towards low degrees, and the model error of a low degree
  // then makes good corners look like outliers: with outliers found, the search runs again
  // without them, and with a new choice the outlier rounds start again from every row.
  if (!explicit_degrees && !found.empty()) {
    std::vector<int> again;
    int again_total = -1;
    search(rows, &again, &again_total);
    if (again != degrees || again_total != board_total) {
      degrees = again;
      board_total = again_total;
      t = fit_excluding_outliers(degrees, board_total);
    }
  }
  outliers->insert(outliers->end(), found.begin(), found.end());
  out.outliers = static_cast<int>(found.size());
  out.degrees = degrees;
  out.board_total = board_total;
  out.fit = std::move(*t.fit);
  out.loo_rms = t.loo_rms;
  out.loo_max = t.loo.size() ? t.loo.cwiseAbs().maxCoeff() : 0.0;
  return out;
}

// Normalised DLT: the algebraic least-squares homography board → pixel.
Eigen::Matrix3d FitHomography(const std::vector<Eigen::Vector2d>& b,
                              const std::vector<Eigen::Vector2d>& p) {
  auto normaliser = [](const std::vector<Eigen::Vector2d>& v) {
    Eigen::Vector2d mean = Eigen::Vector2d::Zero();
    for (const auto& q : v) mean += q / static_cast<double>(v.size());
    double spread = 0;
    for (const auto& q : v) spread += (q - mean).norm() / static_cast<double>(v.size());
    const double s = spread > 0 ? std::sqrt(2.0) / spread : 1.0;
    Eigen::Matrix3d t;
    t << s, 0, -s * mean.x(), 0, s, -s * mean.y(), 0, 0, 1;
    return t;
  };
  const Eigen::Matrix3d tb = normaliser(b), tp = normaliser(p);
  Eigen::MatrixXd a(2 * b.size(), 9);
  for (size_t i = 0; i < b.size(); ++i) {
    const Eigen::Vector3d x = tb * b[i].homogeneous(), y = tp * p[i].homogeneous();
    a.row(2 * i) << x.transpose(), 0, 0, 0, -y.x() * x.transpose();
    a.row(2 * i + 1) << 0, 0, 0, x.transpose(), -y.y() * x.transpose();
  }
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(a, Eigen::ComputeFullV);
  const Eigen::VectorXd h = svd.matrixV().col(8);
  Eigen::Matrix3d hn;
  hn << h[0], h[1], h[2], h[3], h[4], h[5], h[6], h[7], h[8];
  Eigen::Matrix3d out = tp.inverse() * hn * tb;
  return out / out(2, 2);
}

// The largest forward geometry RMS (px) calibrate accepts.
constexpr double kMaxGeometryRms = 3.0;

double Ms(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace

ExponentSet ComponentExponents(const std::vector<int>& degrees, int board_total) {
  if (board_total < 0) return ExponentSet::Tensor(degrees);
  const ExponentSet tensor = ExponentSet::Tensor(degrees);
  std::vector<MultiIndex> terms;
  for (int i = 0; i < tensor.size(); ++i) {
    MultiIndex e = tensor.term(i);
    if (e[0] + e[1] <= board_total) terms.push_back(std::move(e));
  }
  return ExponentSet::DownwardClosed(static_cast<int>(degrees.size()), terms);
}

std::string DegreesLabel(const std::vector<int>& degrees, int board_total) {
  std::string s;
  if (board_total >= 0) {
    s = "t" + std::to_string(board_total);
    for (size_t i = 2; i < degrees.size(); ++i) s += "," + std::to_string(degrees[i]);
    return s;
  }
  for (size_t i = 0; i < degrees.size(); ++i) s += (i ? "," : "") + std::to_string(degrees[i]);
  return s;
}

std::optional<std::vector<int>> ParseDegrees(const std::string& text, const std::string& flag) {
  if (text.empty() || text == "auto") return std::nullopt;
  std::vector<int> out;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) {
    try {
      size_t used = 0;
      const int v = std::stoi(item, &used);
      if (used != item.size() || v < 0 || v > 20) throw std::invalid_argument(item);
      out.push_back(v);
    } catch (const std::exception&) {
      throw InputError(flag + " '" + text +
                       "': each degree must be an integer from 0 to 20, as in 6,6,0, or 'auto'");
    }
  }
  if (out.size() != 3)
    throw InputError(flag + " '" + text + "': give three degrees S1,S2,S3 (e.g. 6,6,0) or 'auto'");
  return out;
}

Calibration Calibrate(const detect::ManifestDetection& detections,
                      const CalibrationOptions& options,
                      const std::function<void(const std::string&)>& progress) {
  auto say = [&](const std::string& m) {
    if (progress) progress(m);
  };
  if (!(options.q >= 0) || !std::isfinite(options.q))
    throw InputError("q must be a finite number ≥ 0 (the prior's weight in observations)");
  if (!(options.outlier_sigma >= 0) || !std::isfinite(options.outlier_sigma)) {
    throw InputError("outlier_sigma must be a finite number ≥ 0 (0 keeps every point)");
  }
  if (detections.captures.empty()) throw InputError(detections.manifest + ": no captures");
  if (detections.multi_pose) {
    throw InputError(
        detections.manifest +
        ": \"poses\": \"multi\" (one pose per capture) is for the classical solvers of "
        "'orthocal compare'; orthocal's maps are for one fixed pose: calibrate each pose's "
        "manifest on its own");
  }
  if (detections.target.is_chessboard()) {
    throw InputError(detections.manifest +
                     ": chessboard targets are for the classical baselines of 'orthocal compare'; "
                     "calibrate needs an aprilgrid (draw one with 'orthocal target')");
  }
  if (options.screen_captures) {
    Screening screening = ScreenCaptures(detections);
    CalibrationOptions screened = options;
    screened.screen_captures = false;
    Calibration cal = Calibrate(screening.kept, screened, progress);
    cal.excluded_captures = std::move(screening.excluded);
    cal.notes = std::move(screening.notes);
    return cal;
  }
  Calibration cal;
  cal.manifest = detections.manifest;
  cal.target = detections.target;
  cal.q = options.q;
  const detect::CaptureDetection& first = detections.captures.front();
  cal.width = first.width, cal.height = first.height, cal.bit_depth = first.bit_depth;
  std::map<double, int> per_level;
  for (const detect::CaptureDetection& c : detections.captures) {
    if (c.width != cal.width || c.height != cal.height) {
      throw InputError(c.image + ": " + std::to_string(c.width) + "x" + std::to_string(c.height) +
                       " but " + first.image + " is " + std::to_string(cal.width) + "x" +
                       std::to_string(cal.height) +
                       "; one calibration needs one camera and image size");
    }
    ++per_level[c.level];
  }
  for (const auto& [level, n] : per_level) cal.levels.push_back(level);
  cal.cycles = std::min_element(per_level.begin(), per_level.end(), [](auto& a, auto& b) {
                 return a.second < b.second;
               })->second;

  // Geometry: every corner of every capture. Intensity: flats (+ dark) or white gaps.
  const int corners_per_tag = 4;
  Observations geometry_x, geometry_y, intensity;
  std::set<int> corner_ids;
  bool all_flat = true, any_white = false;
  for (const detect::CaptureDetection& c : detections.captures) {
    all_flat = all_flat && c.intensity_source == "flat";
    any_white = any_white || !c.white_samples.empty();
  }
  const double lowest = cal.levels.front();
  std::map<std::pair<double, double>, int> white_ids;
  for (const CornerObservation& k : CornerObservations(detections)) {
    // Leave-out groups are tags: a tag's four corners share its refinement (homography, edge
    // shift), so their errors are correlated, and leaving out one corner alone would let a
    // high degree follow the other three.
    const int g = k.tag;
    corner_ids.insert(k.tag * corners_per_tag + k.corner);
    const std::array<double, 3> x = {k.board_x, k.board_y, k.level};
    geometry_x.Add(x, k.pixel_x, g, k.capture, k.tag, k.corner);
    geometry_y.Add(x, k.pixel_y, g, k.capture, k.tag, k.corner);
    if (all_flat && k.intensity) intensity.Add(x, *k.intensity, g, k.capture, k.tag, k.corner);
    if (all_flat && options.use_dark && k.dark && k.level == lowest) {
      intensity.Add({k.board_x, k.board_y, 0.0}, *k.dark, g, k.capture, k.tag, k.corner);
      cal.dark_used = true;
    }
  }
  if (!all_flat) {
    for (size_t i = 0; i < detections.captures.size(); ++i) {
      for (const detect::WhiteSample& w : detections.captures[i].white_samples) {
        const auto key = std::make_pair(w.board_x, w.board_y);
        if (!white_ids.count(key)) white_ids[key] = static_cast<int>(white_ids.size());
        intensity.Add({w.board_x, w.board_y, detections.captures[i].level}, w.intensity,
                      white_ids[key], static_cast<int>(i), -1, -1);
      }
    }
  }
  if (geometry_x.size() == 0) {
    throw InputError(
        detections.manifest +
        ": no corners were detected in any capture; check the target spec and the images");
  }
  cal.corner_points = static_cast<int>(corner_ids.size());
  cal.observations = geometry_x.size();
  cal.intensity_source = intensity.size() == 0 ? "none" : all_flat ? "flat" : "white_gaps";
  if (!all_flat && !any_white) cal.intensity_source = "none";
  {
    Eigen::MatrixXd x(geometry_x.size(), 3);
    for (int i = 0; i < geometry_x.size(); ++i)
      x.row(i) << geometry_x.x[i][0], geometry_x.x[i][1], geometry_x.x[i][2];
    cal.complete = AnalyzeLattice(x).complete;
  }

  // Degree caps from the lattice: below the number of distinct values on each axis.
  auto distinct = [](const Observations& o, int axis) {
    std::set<double> v;
    for (const auto& x : o.x) v.insert(x[axis]);
    return static_cast<int>(v.size());
  };
  const std::vector<std::string> forward_inputs = {"board_x", "board_y", "level"};
  const std::string board_unit = cal.target.units;
  auto forward_spec = [&](const std::string& name, const std::string& unit, const Observations& o,
                          int level_cap, int min_board) {
    ComponentSpec s;
    s.name = name;
    s.unit = unit;
    s.input_names = forward_inputs;
    s.min_degree = {min_board, min_board, 0};
    s.max_degree = {std::min(options.max_degree, distinct(o, 0) - 1),
                    std::min(options.max_degree, distinct(o, 1) - 1),
                    std::min(level_cap, distinct(o, 2) - 1)};
    s.try_board_total = true;
    return s;
  };
  auto t0 = std::chrono::steady_clock::now();
  say("fitting pixel_x");
  cal.forward.push_back(FitComponent(forward_spec("pixel_x", "px", geometry_x, 2, 1), geometry_x,
                                     options, options.forward_degrees, detections, &cal.outliers));
  say("fitting pixel_y");
  cal.forward.push_back(FitComponent(forward_spec("pixel_y", "px", geometry_y, 2, 1), geometry_y,
                                     options, options.forward_degrees, detections, &cal.outliers));
  // A wrong target spec (rows, cols, first_id) puts tags at the wrong board points: the corners
  // then fit no smooth map. Refuse that rather than write it; real fits are a fraction of a pixel.
  for (const FittedComponent& c : cal.forward) {
    const double rms = c.fit.diagnostics()[0].rms;
    if (!(rms <= kMaxGeometryRms)) {
      char buf[64];
      std::snprintf(buf, sizeof buf, "%.1f", rms);
      throw InputError(detections.manifest + ": the corners fit no smooth map (" + c.name +
                       " RMS " + buf +
                       " px); check that the target spec's rows, cols, tag_size and first_id "
                       "describe the board in the images");
    }
  }
  if (options.geometry_only) intensity = Observations();
  if (intensity.size() > 0) {
    say("fitting intensity");
    ComponentSpec s = forward_spec("intensity", "DN", intensity, 8, 0);
    s.max_degree[0] = std::min(s.max_degree[0], 6);
    s.max_degree[1] = std::min(s.max_degree[1], 6);
    cal.forward.push_back(
        FitComponent(s, intensity, options, options.forward_degrees, detections, &cal.outliers));
  }

  // The inverse, on the forward estimates at the distinct (corner, level) nodes.
  if (!options.geometry_only) say("fitting the inverse");
  std::map<int, std::array<double, 2>> corner_board;  // by tag_id · 4 + corner
  for (int i = 0; i < geometry_x.size(); ++i) {
    corner_board[geometry_x.tag[i] * corners_per_tag + geometry_x.corner[i]] = {geometry_x.x[i][0],
                                                                                geometry_x.x[i][1]};
  }
  const bool with_intensity = intensity.size() > 0;
  // With an intensity, the inverse is fitted at the levels it was measured at (a saturated
  // flat's level is not; calib/capture_screening.h), else at every capture level.
  std::set<double> inverse_levels;
  if (with_intensity) {
    for (const auto& x : intensity.x) inverse_levels.insert(x[2]);
  } else {
    inverse_levels.insert(cal.levels.begin(), cal.levels.end());
  }
  if (cal.dark_used) inverse_levels.insert(0.0);
  const int inverse_dims = with_intensity ? 3 : 2;
  cal.inverse_inputs = {"pixel_x", "pixel_y"};
  if (with_intensity) cal.inverse_inputs.push_back("intensity");
  // The dark frame's nodes (level 0) have no geometry of their own: their pixels are the lowest
  // capture level's, and they enter the level inverse only.
  Observations inv_bx, inv_by, inv_level;
  for (const auto& [g, b] : corner_board) {
    for (double level : inverse_levels) {
      const bool dark = cal.dark_used && level == 0.0;
      const Eigen::Vector3d xg(b[0], b[1], dark ? lowest : level), x(b[0], b[1], level);
      const std::array<double, 3> y_hat = {
          cal.forward[0].fit.map().Evaluate(xg)[0], cal.forward[1].fit.map().Evaluate(xg)[0],
          with_intensity ? cal.forward[2].fit.map().Evaluate(x)[0] : 0.0};
      const int tag = g / corners_per_tag, corner = g % corners_per_tag;
      if (!dark) {
        inv_bx.Add(y_hat, b[0], tag, -1, tag, corner);
        inv_by.Add(y_hat, b[1], tag, -1, tag, corner);
      }
      inv_level.Add(y_hat, level, tag, -1, tag, corner);
    }
  }
  const int intensity_levels = static_cast<int>(inverse_levels.size());
  const int capture_levels = static_cast<int>(inverse_levels.size()) - (cal.dark_used ? 1 : 0);
  auto inverse_spec = [&](const std::string& name, const std::string& unit, int intensity_cap,
                          int min_pixel, int levels_available) {
    ComponentSpec s;
    s.name = name;
    s.unit = unit;
    s.input_names = cal.inverse_inputs;
    s.dims = inverse_dims;
    s.min_degree.assign(inverse_dims, 0);
    s.min_degree[0] = s.min_degree[1] = min_pixel;
    s.max_degree.assign(inverse_dims, options.max_degree);
    if (with_intensity)
      s.max_degree[2] = std::max(0, std::min(intensity_cap, levels_available - 1));
    return s;
  };
  std::optional<std::vector<int>> inverse_degrees = options.inverse_degrees;
  if (inverse_degrees && !with_intensity) inverse_degrees->resize(2);
  CalibrationOptions inverse_options = options;
  inverse_options.outlier_sigma = 0;  // the forward estimates are smooth: nothing to exclude
  if (!options.geometry_only) {
    cal.inverse.push_back(FitComponent(inverse_spec("board_x", board_unit, 2, 1, capture_levels),
                                       inv_bx, inverse_options, inverse_degrees, detections,
                                       &cal.outliers));
    cal.inverse.push_back(FitComponent(inverse_spec("board_y", board_unit, 2, 1, capture_levels),
                                       inv_by, inverse_options, inverse_degrees, detections,
                                       &cal.outliers));
  }
  if (!options.geometry_only && with_intensity && intensity_levels >= 2) {
    ComponentSpec s = inverse_spec("level", "level", 8, 0, intensity_levels);
    s.max_degree[0] = std::min(s.max_degree[0], 6);
    s.max_degree[1] = std::min(s.max_degree[1], 6);
    cal.inverse.push_back(
        FitComponent(s, inv_level, inverse_options, inverse_degrees, detections, &cal.outliers));
  }

  // The least-squares homography of the regular parts at the top level, for camera-frame
  // undistortion.
  std::vector<Eigen::Vector2d> b, p;
  for (const auto& [g, bb] : corner_board) {
    const Eigen::Vector3d x(bb[0], bb[1], cal.levels.back());
    b.emplace_back(bb[0], bb[1]);
    p.emplace_back(cal.forward[0].fit.map().Evaluate(x)[0],
                   cal.forward[1].fit.map().Evaluate(x)[0]);
  }
  if (b.size() >= 4) cal.board_to_pixel = FitHomography(b, p);
  say("fitted in " + std::to_string(static_cast<int>(Ms(t0))) + " ms");
  return cal;
}

}  // namespace orthocal::calib
