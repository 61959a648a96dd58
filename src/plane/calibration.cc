#include "orthocal/plane/calibration.h"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <functional>
#include <limits>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include <Eigen/Dense>

#include "orthocal/core/error.h"
#include "orthocal/core/lattice.h"
#include "orthocal/detect/corner_observations.h"
#include "plane_component.h"

namespace orthocal::plane {
namespace {

using Progress = std::function<void(const std::string&)>;

// A tag's corners: the leave-out groups and the corner keys (tag_id · 4 + corner).
constexpr int kCornersPerTag = 4;

struct PlaneObservations {
  Observations geometry_x, geometry_y, intensity;
};

// The board point of every corner, by tag_id · 4 + corner.
using CornerBoard = std::map<int, std::array<double, 2>>;

CornerBoard CornerBoardOf(const Observations& geometry_x) {
  CornerBoard corner_board;
  for (int i = 0; i < geometry_x.size(); ++i) {
    corner_board[geometry_x.tag[i] * kCornersPerTag + geometry_x.corner[i]] = {geometry_x.x[i][0],
                                                                               geometry_x.x[i][1]};
  }
  return corner_board;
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

// The calibration's frame: its source, image size, levels and repeat cycles. Throws InputError
// for captures of different sizes.
Calibration PlaneFrame(const detect::ManifestDetection& detections,
                       const CalibrationOptions& options) {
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

  return cal;
}

// Every corner of every capture for the geometry; for the intensity the flats (and the dark
// frame) at the corners, or the white gaps. Sets the calibration's counts and intensity source.
// Throws InputError when no corner was detected.
PlaneObservations GatherObservations(const detect::ManifestDetection& detections,
                                     const CalibrationOptions& options, Calibration* out) {
  Calibration& cal = *out;
  PlaneObservations po;
  Observations &geometry_x = po.geometry_x, &geometry_y = po.geometry_y, &intensity = po.intensity;
  std::set<int> corner_ids;
  bool all_flat = true, any_white = false;
  for (const detect::CaptureDetection& c : detections.captures) {
    all_flat = all_flat && c.intensity_source == "flat";
    any_white = any_white || !c.white_samples.empty();
  }
  const double lowest = cal.levels.front();
  std::map<std::pair<double, double>, int> white_ids;
  for (const detect::CornerObservation& k : detect::CornerObservations(detections)) {
    // Leave-out groups are tags: a tag's four corners share its refinement (homography, edge
    // shift), so their errors are correlated, and leaving out one corner alone would let a
    // high degree follow the other three.
    const int g = k.tag;
    corner_ids.insert(k.tag * kCornersPerTag + k.corner);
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

  return po;
}

// The forward components: pixel_x and pixel_y over (board_x, board_y, level), and the intensity
// where it was sampled. Throws InputError when the corners fit no smooth map (a wrong target
// spec).
void FitForward(PlaneObservations* po, const detect::ManifestDetection& detections,
                const CalibrationOptions& options, const Progress& say, Calibration* out) {
  Calibration& cal = *out;
  const Observations &geometry_x = po->geometry_x, &geometry_y = po->geometry_y;
  Observations& intensity = po->intensity;
  // Degree caps from the lattice: below the number of distinct values on each axis.
  auto distinct = [](const Observations& o, int axis) {
    std::set<double> v;
    for (const auto& x : o.x) v.insert(x[axis]);
    return static_cast<int>(v.size());
  };
  const std::vector<std::string> forward_inputs = {"board_x", "board_y", "level"};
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
}

// The inverse components, on the forward estimates at the distinct (corner, level) nodes:
// board_x and board_y over the pixel (and intensity), and the level where there is an intensity.
void FitInverse(const PlaneObservations& po, const CornerBoard& corner_board,
                const detect::ManifestDetection& detections, const CalibrationOptions& options,
                const Progress& say, Calibration* out) {
  Calibration& cal = *out;
  const Observations& intensity = po.intensity;
  const double lowest = cal.levels.front();
  const std::string board_unit = cal.target.units;
  // The inverse, on the forward estimates at the distinct (corner, level) nodes.
  if (!options.geometry_only) say("fitting the inverse");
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
      const int tag = g / kCornersPerTag, corner = g % kCornersPerTag;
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
}

// The least-squares homography of the regular parts at the top level, for camera-frame
// undistortion.
void FitBoardToPixel(const CornerBoard& corner_board, Calibration* out) {
  Calibration& cal = *out;
  std::vector<Eigen::Vector2d> b, p;
  for (const auto& [g, bb] : corner_board) {
    const Eigen::Vector3d x(bb[0], bb[1], cal.levels.back());
    b.emplace_back(bb[0], bb[1]);
    p.emplace_back(cal.forward[0].fit.map().Evaluate(x)[0],
                   cal.forward[1].fit.map().Evaluate(x)[0]);
  }
  if (b.size() >= 4) cal.board_to_pixel = FitHomography(b, p);
}

}  // namespace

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
  const Progress say = [&](const std::string& m) {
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
  if (detections.target.is_checkered()) {
    throw InputError(detections.manifest + ": " + detections.target.type +
                     " targets are for the classical baselines of 'orthocal compare'; "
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
  Calibration cal = PlaneFrame(detections, options);
  PlaneObservations po = GatherObservations(detections, options, &cal);
  const auto t0 = std::chrono::steady_clock::now();
  FitForward(&po, detections, options, say, &cal);
  const CornerBoard corner_board = CornerBoardOf(po.geometry_x);
  FitInverse(po, corner_board, detections, options, say, &cal);
  FitBoardToPixel(corner_board, &cal);
  say("fitted in " + std::to_string(static_cast<int>(Ms(t0))) + " ms");
  return cal;
}

}  // namespace orthocal::plane
