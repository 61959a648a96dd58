#include "photometry_comparison.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <optional>
#include <set>

#include <opencv2/core.hpp>

#include "orthocal/classical/response_curve.h"
#include "orthocal/core/error.h"
#include "orthocal/io/image_io.h"
#include "scoring.h"

namespace orthocal::compare {
namespace {

using Obs = detect::CornerObservation;

detect::ManifestDetection WithoutLevel(const detect::ManifestDetection& d, double level) {
  detect::ManifestDetection out = d;
  out.captures.clear();
  for (const detect::CaptureDetection& c : d.captures) {
    if (c.level != level) out.captures.push_back(c);
  }
  return out;
}

// Per board corner (tag · 4 + corner) and capture level: the mean flat intensity there.
using LevelSamples = std::map<double, std::map<int, double>>;

LevelSamples MeanIntensities(const std::vector<Obs>& obs) {
  std::map<double, std::map<int, std::pair<double, int>>> sums;
  for (const Obs& o : obs) {
    if (!o.intensity) continue;
    auto& s = sums[o.level][o.tag * 4 + o.corner];
    s.first += *o.intensity;
    ++s.second;
  }
  LevelSamples out;
  for (const auto& [level, m] : sums) {
    for (const auto& [key, s] : m) out[level][key] = s.first / s.second;
  }
  return out;
}

// The capture level nearest `level` among `levels` (ties: the higher).
double Nearest(const std::set<double>& levels, double level) {
  double best = *levels.begin();
  for (double l : levels) {
    if (std::abs(l - level) <= std::abs(best - level)) best = l;
  }
  return best;
}

// What the photometry comparison works from: the capture levels, the flats' mean intensities,
// the response curves' exposure stack.
struct PhotometryData {
  std::set<double> capture_levels;
  bool with_dark = false;
  LevelSamples means;
  double full_scale = 255.0;
  // The response curves' exposure stack: the first capture of each level (the board's black and
  // white give every level a wide range of values; a flat's values span only its vignetting, and
  // stacks of flats leave the curve between them undetermined).
  std::map<double, std::string> stack_paths;
  std::map<double, cv::Mat> stack;  // read when first needed; an unreadable one fails those rows
  int flat_count = 0;
  double pixels = 0;
};

// The photometry's data, or a note on `out` saying why it is skipped. Fills out->heldout_levels.
std::optional<PhotometryData> PhotometryInputs(const detect::CaptureManifest& manifest,
                                               const detect::ManifestDetection& detections,
                                               const std::vector<Obs>& obs, Comparison* out) {
  PhotometryData d;
  bool all_flat = !detections.captures.empty();
  for (const detect::CaptureDetection& c : detections.captures) {
    all_flat = all_flat && c.intensity_source == "flat";
    d.capture_levels.insert(c.level);
  }
  std::set<double> flat_levels;
  for (const detect::ManifestImage& f : manifest.flats) flat_levels.insert(f.level);
  if (!all_flat || d.capture_levels.size() < 2) {
    out->notes.push_back(
        "photometry: skipped, it needs a flat at every capture level and at least two levels "
        "(three with the dark frame)");
    return std::nullopt;
  }
  for (double l : d.capture_levels) {
    if (l > *flat_levels.begin() && l < *flat_levels.rbegin()) out->heldout_levels.push_back(l);
  }
  if (out->heldout_levels.empty()) {
    out->notes.push_back(
        "photometry: skipped, no capture level lies strictly inside the flats' levels (add a dark "
        "frame or a third level)");
    return std::nullopt;
  }
  d.with_dark = manifest.FlatAt(0.0) != nullptr;
  d.means = MeanIntensities(obs);
  d.full_scale = detections.captures.front().bit_depth == 16 ? 65535.0 : 255.0;
  for (const detect::ManifestImage& m : manifest.captures) {
    if (m.level > 0 && !d.stack_paths.count(m.level)) d.stack_paths[m.level] = m.path;
  }
  d.flat_count =
      static_cast<int>(std::count_if(manifest.flats.begin(), manifest.flats.end(),
                                     [](const detect::ManifestImage& f) { return f.level > 0; }));
  d.pixels = static_cast<double>(out->width) * out->height;
  return d;
}

// One fold of the photometry comparison: the held-out level (−1: the fit to every level), the
// remaining levels and the scored points (the held-out level's, or every level's).
struct PhotometryFold {
  double held_level = -1;
  bool full = true;
  std::set<double> train_levels;
  std::vector<const Obs*> scored;
  Errors* Target(Accumulator& a) const { return full ? &a.fit : &a.held; }
};

double RelativeError(double estimate, double level) { return 100.0 * (estimate - level) / level; }

// orthocal: calibrate on the remaining levels, then the level inverse.
void ScoreOrthocalLevels(const detect::ManifestDetection& detections, const CompareOptions& options,
                         const PhotometryFold& f, Accumulator& orthocal) {
  try {
    const auto t0 = Clock::now();
    plane::CalibrationOptions o;
    o.forward_degrees = options.degrees;
    const plane::Calibration cal =
        plane::Calibrate(f.full ? detections : WithoutLevel(detections, f.held_level), o);
    const double ms = MsSince(t0);
    const plane::FittedComponent* level = cal.Inverse("level");
    const plane::FittedComponent* intensity = cal.Forward("intensity");
    if (!level || !intensity)
      throw InputError("the calibration has no level inverse with these levels");
    const PolynomialMap& map = level->fit.map();
    for (const Obs* q : f.scored)
      f.Target(orthocal)->Add(RelativeError(
          map.Evaluate(Eigen::Vector3d(q->pixel_x, q->pixel_y, *q->intensity))[0], q->level));
    if (f.full) {
      orthocal.row.fit_ms = ms;
      orthocal.row.params = Terms(*intensity) + Terms(*level);
      orthocal.row.note =
          "intensity " + plane::DegreesLabel(intensity->degrees, intensity->board_total) +
          ", level inverse " + plane::DegreesLabel(level->degrees, level->board_total) +
          (cal.dark_used ? ", dark frame used" : "") + " (fit_ms: the whole calibration)";
    }
  } catch (const Error& e) {  // the method failed on this fold: a row, not the end
    orthocal.Fail(e.what());
  }
}

// Flat-field division and the response curves, with the nearest remaining flat as the gain.
// At the fit to every level, every point's own flat is the nearest: 0 by construction.
void ScoreFlatAndResponse(PhotometryData& d, const PhotometryFold& f, Accumulator& flat_field,
                          std::map<ResponseMethod, Accumulator>& response) {
  std::map<ResponseMethod, ResponseCurve> curves;
  std::map<ResponseMethod, double> curve_ms;
  for (auto& [m, a] : response) {
    try {
      std::vector<cv::Mat> images;
      std::vector<double> times;
      for (double l : f.train_levels) {
        if (!d.stack_paths.count(l)) continue;
        if (!d.stack.count(l)) d.stack[l] = io::ReadGrayImage(d.stack_paths.at(l));
        images.push_back(d.stack.at(l));
        times.push_back(l);
      }
      const auto t1 = Clock::now();
      curves[m] = FitResponse(m, images, times);
      curve_ms[m] = MsSince(t1);
    } catch (const Error& e) {  // the method failed on this fold: a row, not the end
      a.Fail(e.what());
    }
  }
  for (const Obs* q : f.scored) {
    const double reference = Nearest(f.train_levels, q->level);
    const auto& at = d.means.at(reference);
    const auto it = at.find(q->tag * 4 + q->corner);
    if (it == at.end()) continue;
    const double flat = it->second, dark = d.with_dark && q->dark ? *q->dark : 0.0;
    if (flat - dark > 0)
      f.Target(flat_field)
          ->Add(RelativeError(reference * (*q->intensity - dark) / (flat - dark), q->level));
    for (auto& [m, curve] : curves) {
      const double scale = 255.0 / d.full_scale;
      const double r = curve.Evaluate(flat * scale);
      if (r > 0)
        f.Target(response[m])
            ->Add(RelativeError(reference * curve.Evaluate(*q->intensity * scale) / r, q->level));
    }
  }
  if (f.full) {
    const int flats = d.flat_count + (d.with_dark ? 1 : 0);
    flat_field.row.params = static_cast<int>(d.pixels) * flats;
    flat_field.row.fit_ms = 0.0;
    flat_field.row.note = std::string("nearest flat") +
                          (d.with_dark ? ", dark frame subtracted" : "") +
                          "; params: one per pixel per flat";
    for (auto& [m, a] : response) {
      a.row.params = 256 + static_cast<int>(d.pixels) * d.flat_count;
      a.row.fit_ms = curve_ms.count(m) ? curve_ms[m] : 0.0;
      a.row.note =
          "response from one capture per level (levels as exposure times), nearest flat as the "
          "gain map";
    }
  }
}

}  // namespace

void ComparePhotometry(const detect::CaptureManifest& manifest,
                       const detect::ManifestDetection& detections, const CompareOptions& options,
                       const std::vector<Obs>& obs, Comparison* out,
                       const std::function<void(const std::string&)>& say) {
  if (detections.multi_pose) {
    out->notes.push_back("photometry: skipped, a multi-pose set has no brightness lattice");
    return;
  }
  std::optional<PhotometryData> data = PhotometryInputs(manifest, detections, obs, out);
  if (!data) return;
  Accumulator orthocal, flat_field;
  orthocal.row.method = "orthocal";
  flat_field.row.method = "flat-field";
  std::map<ResponseMethod, Accumulator> response;
  for (ResponseMethod m : {ResponseMethod::kDebevec, ResponseMethod::kRobertson})
    response[m].row.method = ResponseName(m);

  // fold: the held-out level, or −1 for the fit to every level.
  std::vector<double> folds = {-1.0};
  folds.insert(folds.end(), out->heldout_levels.begin(), out->heldout_levels.end());
  for (const double held_level : folds) {
    PhotometryFold f;
    f.held_level = held_level;
    f.full = held_level < 0;
    say(f.full ? "photometry: fitting every method to every level"
               : "photometry: holding out level " + Fixed(held_level, 4));
    for (double l : data->capture_levels) {
      if (l != held_level) f.train_levels.insert(l);
    }
    for (const Obs& o : obs) {
      if (o.intensity && (f.full ? o.level > 0 : o.level == held_level)) f.scored.push_back(&o);
    }
    ScoreOrthocalLevels(detections, options, f, orthocal);
    ScoreFlatAndResponse(*data, f, flat_field, response);
  }
  for (Accumulator* a : {&orthocal, &flat_field, &response[ResponseMethod::kDebevec],
                         &response[ResponseMethod::kRobertson]}) {
    a->row.kind = "photometry";
    a->row.unit = "%";
    out->rows.push_back(a->Finish());
  }
}

}  // namespace orthocal::compare
