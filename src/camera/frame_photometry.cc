#include "orthocal/camera/frame_photometry.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include <opencv2/core.hpp>

#include "orthocal/core/error.h"
#include "orthocal/core/model_selection.h"
#include "orthocal/core/robust_statistics.h"
#include "orthocal/core/scattered_fit.h"
#include "orthocal/detect/board_detector.h"
#include "orthocal/io/image_io.h"
#include "photometry_physics.h"

namespace orthocal::camera {
namespace {

using Sample = PhotometrySample;

// The hull shrunk towards its centroid by `fraction`: the board's white reaches past its corners,
// but the hull's own edge runs through tag corners.
std::vector<Eigen::Vector2d> Shrunk(const std::vector<Eigen::Vector2d>& hull, double fraction) {
  Eigen::Vector2d c = Eigen::Vector2d::Zero();
  for (const Eigen::Vector2d& p : hull) c += p / static_cast<double>(hull.size());
  std::vector<Eigen::Vector2d> out;
  for (const Eigen::Vector2d& p : hull) out.push_back(c + (1.0 - fraction) * (p - c));
  return out;
}

struct Fit {
  model::ModelComponent component;
  double rms = 0;  // relative level error
};

// level over (pixel_x, pixel_y, intensity), or intensity over (pixel_x, pixel_y, level) when
// `forward`, on the samples `use` selects.
Fit FitSamples(const std::vector<Sample>& samples, const std::vector<bool>& use, int d, int k,
               bool forward) {
  int n = 0;
  for (bool u : use) n += u;
  Eigen::MatrixXd x(n, 3), z(n, 1);
  int row = 0;
  for (size_t i = 0; i < samples.size(); ++i) {
    if (!use[i]) continue;
    const Sample& s = samples[i];
    x.row(row) << s.x, s.y, forward ? s.level : s.intensity;
    z(row, 0) = forward ? s.intensity : s.level;
    ++row;
  }
  ScatteredFitOptions options;
  options.input_names = {"pixel_x", "pixel_y", forward ? "level" : "intensity"};
  options.output_names = {forward ? "intensity" : "level"};
  const ScatteredFit fit = FitScattered(ExponentSet::TensorWithPlaneTotal({d, d, k}, d), x, z,
                                        AxisScaling::FromPoints(x), options);
  Fit out;
  model::ModelComponent& c = out.component;
  c.name = forward ? "intensity" : "level";
  c.unit = forward ? "DN" : "level";
  c.map = fit.map;
  c.degrees = {d, d, k};
  c.board_total = d;
  c.basis = "general";
  c.stats.observations = n;
  c.stats.rms = std::sqrt(fit.residuals.squaredNorm() / std::max(1, n));
  c.stats.max = fit.residuals.cwiseAbs().maxCoeff();
  double relative = 0;
  row = 0;
  for (size_t i = 0; i < samples.size(); ++i) {
    if (!use[i]) continue;
    if (!forward) relative += std::pow(fit.residuals(row, 0) / samples[i].level, 2);
    ++row;
  }
  out.rms = std::sqrt(relative / std::max(1, n));
  return out;
}

// The relative level error of a level model on the samples `use` selects.
template <class LevelOf>
double RelativeErrorOf(const LevelOf& level_of, const std::vector<Sample>& samples,
                       const std::vector<bool>& use) {
  double sum = 0;
  int n = 0;
  for (size_t i = 0; i < samples.size(); ++i) {
    if (!use[i]) continue;
    const Sample& s = samples[i];
    sum += std::pow((level_of(s) - s.level) / s.level, 2);
    ++n;
  }
  return std::sqrt(sum / std::max(1, n));
}

// A level component as a function of a sample (one thread).
class ComponentLevel {
 public:
  explicit ComponentLevel(const model::ModelComponent& c)
      : c_(c), scratch_(static_cast<size_t>(c.map.scratch_size())) {}
  double operator()(const Sample& s) const {
    const double x[3] = {s.x, s.y, s.intensity};
    double level = 0;
    c_.map.Evaluate(x, &level, scratch_.data());
    return level;
  }

 private:
  const model::ModelComponent& c_;
  mutable std::vector<double> scratch_;
};

double RelativeError(const model::ModelComponent& c, const std::vector<Sample>& samples,
                     const std::vector<bool>& use) {
  return RelativeErrorOf(ComponentLevel(c), samples, use);
}

// The flats of the used views at positive levels and, for a view without any, the white gaps of
// its captures; with the levels they are at.
struct Flat {
  int view;
  const detect::ManifestImage* image;
};
struct Sources {
  std::vector<Flat> flats;
  std::vector<Sample> white;
  std::set<double> levels;
};

Sources FindSources(const detect::CaptureManifest& manifest, const model::CameraModel& m,
                    const detect::ManifestDetection* detections) {
  Sources out;
  for (size_t v = 0; v < m.views.size(); ++v) {
    const model::CameraView& view = m.views[v];
    if (view.excluded || view.hull.size() < 3) continue;
    const size_t before = out.flats.size();
    for (const detect::ManifestImage& f : manifest.flats) {
      if (f.pose == view.id && f.level > 0) {
        out.flats.push_back({static_cast<int>(v), &f});
        out.levels.insert(f.level);
      }
    }
    if (out.flats.size() > before || !detections) continue;
    for (const detect::CaptureDetection& c : detections->captures) {
      if (c.pose != view.id || !(c.level > 0) || c.white_samples.empty()) continue;
      for (const detect::WhiteSample& w : c.white_samples)
        out.white.push_back({static_cast<int>(v), w.pixel_x, w.pixel_y, w.intensity, c.level});
      out.levels.insert(c.level);
    }
  }
  return out;
}

// The samples' step: as fine as options.step, coarse enough for options.max_samples over the
// flats' hulls.
double SampleStep(const std::vector<Flat>& flats, const model::CameraModel& m,
                  const FramePhotometryOptions& options) {
  double area = 0;
  for (const Flat& f : flats) {
    const auto& h = m.views[static_cast<size_t>(f.view)].hull;
    for (size_t i = 0; i < h.size(); ++i) {
      const Eigen::Vector2d& a = h[i];
      const Eigen::Vector2d& b = h[(i + 1) % h.size()];
      area += 0.5 * (a.x() * b.y() - b.x() * a.y());
    }
  }
  double step = options.step;
  while (std::abs(area) / (step * step) > options.max_samples) step *= 1.25;
  return step;
}

// Every flat sampled on a grid `step` px apart within its view's hull (shrunk by 3 %), the flats
// in parallel. Throws InputError for a flat that cannot be read or has another size.
std::vector<Sample> SampleFlats(const std::vector<Flat>& flats, const model::CameraModel& m,
                                double step) {
  std::vector<std::vector<Sample>> per_flat(flats.size());
  std::vector<std::string> errors(flats.size());
  cv::parallel_for_(cv::Range(0, static_cast<int>(flats.size())), [&](const cv::Range& range) {
    for (int i = range.start; i < range.end; ++i) {
      const Flat& f = flats[static_cast<size_t>(i)];
      try {
        const cv::Mat image = io::ReadGrayImage(f.image->path);
        if (image.cols != m.width || image.rows != m.height) {
          errors[static_cast<size_t>(i)] = f.image->path + ": the flat is " +
                                           std::to_string(image.cols) + "x" +
                                           std::to_string(image.rows) + " but the camera is " +
                                           std::to_string(m.width) + "x" + std::to_string(m.height);
          continue;
        }
        const std::vector<Eigen::Vector2d> hull =
            Shrunk(m.views[static_cast<size_t>(f.view)].hull, 0.03);
        double x0 = 1e300, y0 = 1e300, x1 = -1e300, y1 = -1e300;
        for (const Eigen::Vector2d& p : hull)
          x0 = std::min(x0, p.x()), y0 = std::min(y0, p.y()), x1 = std::max(x1, p.x()),
          y1 = std::max(y1, p.y());
        int excluded = 0;
        for (double y = std::ceil(y0 / step) * step; y <= y1; y += step) {
          for (double x = std::ceil(x0 / step) * step; x <= x1; x += step) {
            if (!model::InsideConvexPolygon(hull, Eigen::Vector2d(x, y))) continue;
            const auto v = detect::SampleFlat(image, x, y, &excluded);
            if (v) per_flat[static_cast<size_t>(i)].push_back({f.view, x, y, *v, f.image->level});
          }
        }
      } catch (const InputError& e) {
        // the image cannot be read: reported below, after the other threads
        errors[static_cast<size_t>(i)] = e.what();
      }
    }
  });
  for (const std::string& e : errors) {
    if (!e.empty()) throw InputError(e);
  }
  std::vector<Sample> samples;
  for (const auto& s : per_flat) samples.insert(samples.end(), s.begin(), s.end());
  return samples;
}

// Gross outliers first (a white-gap sample that caught some ink, a flat pixel at the board's
// edge): relative residuals beyond 6 robust sigmas of a separable fit (pixel degree 4, log
// intensity degree 2: the physics, right at any number of levels), in two rounds; a round that
// would drop half the samples is taken back. Returns how many were excluded.
int ExcludeGrossOutliers(std::vector<Sample>* samples) {
  auto mark = [&](std::vector<Sample>* s) {
    const std::vector<bool> every(s->size(), true);
    SeparableLevel probe;
    try {
      probe = FitSeparableLevel(*s, every, 4, 2);
    } catch (const NumericalFailure&) {
      return 0;  // too few samples for the probe: none can be judged
    }
    std::vector<double> relative(s->size());
    for (size_t i = 0; i < s->size(); ++i) {
      const Sample& x = (*s)[i];
      relative[i] = (probe.Level(x.x, x.y, x.intensity) - x.level) / x.level;
    }
    const double sigma = MadSigma(relative);
    std::vector<Sample> kept;
    for (size_t i = 0; i < s->size(); ++i) {
      if (std::abs(relative[i]) <= 6 * sigma) kept.push_back((*s)[i]);
    }
    const int found = static_cast<int>(s->size() - kept.size());
    *s = std::move(kept);
    return found;
  };
  auto keep = [&](int, const std::vector<Sample>& before) {
    return !(samples->size() < before.size() / 2);
  };
  auto refit = [](std::vector<Sample>*, int) { return true; };  // the next round fits again
  return RunOutlierRounds(samples, 2, mark, keep, refit).excluded;
}

// The samples' own scatter, relative: half the mean square difference of the residuals of
// neighbouring samples (consecutive ones of a capture or flat, within 48 px, at one level),
// whose model error is the same.
template <class LevelOf>
double SampleScatter(const LevelOf& level_of, const std::vector<Sample>& samples) {
  double sum = 0;
  int pairs = 0;
  for (size_t i = 1; i < samples.size(); ++i) {
    const Sample &a = samples[i - 1], &b = samples[i];
    if (a.view != b.view || a.level != b.level || std::hypot(a.x - b.x, a.y - b.y) > 48) continue;
    sum += std::pow((level_of(a) - a.level) / a.level - (level_of(b) - b.level) / b.level, 2);
    ++pairs;
  }
  return pairs ? std::sqrt(sum / (2.0 * pairs)) : 0.0;
}

double SampleScatter(const model::ModelComponent& c, const std::vector<Sample>& samples) {
  return SampleScatter(ComponentLevel(c), samples);
}

// A held-out error with the samples' scatter taken out: the model's own.
double ModelError(double held_out, double scatter) {
  return std::sqrt(std::max(0.0, held_out * held_out - scatter * scatter));
}

// The separable structure's degrees are chosen by five folds over views: two, each on half of
// them, leave the frame's edges to one half and favour too low a pixel degree there (4 where
// 6 holds out better against the truth on testdata/scenes/photometry_two_levels_30.json).
constexpr int kSeparableFolds = 5;

// The level model: the joint polynomial in (pixel, intensity) of degrees d and k, or the
// separable one (photometry_physics.h) of degrees d in the pixel and k in the log intensity.
struct LevelChoice {
  bool separable = false;
  int d = 0, k = 0;
};

// The level model by two folds over views (even views against odd ones), chosen by
// StepwiseChoice with kPhotometryDegreeMargin (model_selection.h) within each structure, in order
// of d, then k; the separable choice (fewer terms, and the physics) unless the joint one holds
// out better by the margin. Its held-out error goes to *best_error. nullopt when no model can be
// fitted.
std::optional<LevelChoice> ChooseLevelModel(const std::vector<Sample>& samples, int level_count,
                                            const FramePhotometryOptions& options,
                                            double* best_error) {
  std::vector<int> ds =
      options.pixel_degree ? std::vector<int>{*options.pixel_degree} : std::vector<int>{2, 4, 6, 8};
  // At a fixed pixel the samples sit at the captured levels only: a joint degree in intensity of
  // levels − 1 would pass through them and swing between them, where a user's levels also fall.
  // Two fewer than the levels (3 at most, which follows a gamma of 2.2 to 1e-4) keeps a fit. The
  // separable model's response is one curve for the whole frame, which vignetting spreads over
  // many intensities: degrees 1 (a gamma curve) to 3.
  std::vector<int> ks, separable_ks = {1, 2, 3};
  if (options.intensity_degree)
    ks = separable_ks = {*options.intensity_degree};
  else
    for (int k = 1; k <= std::max(1, std::min(3, level_count - 2)); ++k) ks.push_back(k);
  using Key = std::tuple<int, int, int>;  // separable first (0), joint (1); d; k
  auto terms_of = [](const Key& key) {
    const auto [kind, d, k] = key;
    return kind == 0 ? SeparableTerms(d, k) : (d + 1) * (d + 2) / 2 * (k + 1);
  };
  auto error_of = [&](const auto& model, const std::vector<bool>& use) {
    if constexpr (std::is_same_v<std::decay_t<decltype(model)>, SeparableLevel>) {
      return RelativeErrorOf([&](const Sample& x) { return model.Level(x.x, x.y, x.intensity); },
                             samples, use);
    } else {
      return RelativeErrorOf(ComponentLevel(model), samples, use);
    }
  };
  // K folds by view (view mod K): the held-out RMS over all of them.
  auto held_out_in = [&](int folds, const auto& fit) {
    double sum = 0;
    for (int f = 0; f < folds; ++f) {
      std::vector<bool> in(samples.size()), out(samples.size());
      for (size_t i = 0; i < samples.size(); ++i)
        out[i] = samples[i].view % folds == f, in[i] = !out[i];
      const double e = error_of(fit(in), out);
      sum += e * e;
    }
    return std::sqrt(sum / folds);
  };
  auto separable_of = [&](int d, int k) {
    return [&samples, d, k](const std::vector<bool>& use) {
      return FitSeparableLevel(samples, use, d, k);
    };
  };
  std::vector<std::pair<Key, double>> scores[2];
  for (int kind = 0; kind < 2; ++kind) {
    for (int d : ds) {
      for (int k : kind == 0 ? separable_ks : ks) {
        if (terms_of({kind, d, k}) * 4 > static_cast<int>(samples.size())) continue;
        try {
          const double error = kind == 0 ? held_out_in(kSeparableFolds, separable_of(d, k))
                                         : held_out_in(2, [&](const std::vector<bool>& use) {
                                             return FitSamples(samples, use, d, k, false).component;
                                           });
          scores[kind].push_back({{kind, d, k}, error});
        } catch (const NumericalFailure&) {
          continue;  // a fold cannot support these degrees
        }
      }
    }
  }
  // Each structure's choice, then the separable one unless the joint one's own error (the
  // samples' scatter taken out of both) is lower by the margin: it has fewer terms.
  std::optional<std::pair<Key, double>> chosen[2];
  for (int kind = 0; kind < 2; ++kind) {
    if (scores[kind].empty()) continue;
    chosen[kind] = StepwiseChoice(scores[kind], kPhotometryDegreeMargin, terms_of);
    if (!std::isfinite(chosen[kind]->second)) chosen[kind].reset();
  }
  if (!chosen[0] && !chosen[1]) return std::nullopt;
  // The separable choice's error by the joint one's two folds, to compare them.
  if (chosen[0]) {
    chosen[0]->second =
        held_out_in(2, separable_of(std::get<1>(chosen[0]->first), std::get<2>(chosen[0]->first)));
  }
  bool separable = chosen[0] && !chosen[1];
  if (chosen[0] && chosen[1]) {
    const std::vector<bool> all(samples.size(), true);
    const SeparableLevel sep = FitSeparableLevel(samples, all, std::get<1>(chosen[0]->first),
                                                 std::get<2>(chosen[0]->first));
    const double scatter =
        SampleScatter([&](const Sample& x) { return sep.Level(x.x, x.y, x.intensity); }, samples);
    separable = ModelError(chosen[0]->second, scatter) <=
                (1 + kPhotometryDegreeMargin) * ModelError(chosen[1]->second, scatter);
  }
  const auto& [choice, error] = *chosen[separable ? 0 : 1];
  *best_error = error;
  return LevelChoice{separable, std::get<1>(choice), std::get<2>(choice)};
}

// The joint polynomial that stands for a separable level in calib.json: fitted to samples of it
// over its domain (16 intensities at each of about 2000 of the samples' pixels), the first within
// 0.02 % of it (relative RMS) in order of terms, or the closest.
Fit JointOf(const SeparableLevel& separable, const std::vector<Sample>& samples, double level_min,
            double level_max, std::vector<Sample>* dense_out) {
  const int stride = std::max(1, static_cast<int>(samples.size() / 2000));
  std::vector<Sample> dense = DenseSamples(separable, samples, level_min, level_max, stride, 16);
  const std::vector<bool> all(dense.size(), true);
  std::vector<std::pair<int, int>> degrees;
  for (int d : {separable.pixel_degree, separable.pixel_degree + 2}) {
    for (int k = 2; k <= 5; ++k) degrees.push_back({d, k});
  }
  auto terms = [](const std::pair<int, int>& dk) {
    return (dk.first + 1) * (dk.first + 2) / 2 * (dk.second + 1);
  };
  std::stable_sort(degrees.begin(), degrees.end(),
                   [&](const auto& a, const auto& b) { return terms(a) < terms(b); });
  std::optional<Fit> best;
  for (const auto& [d, k] : degrees) {
    if (terms({d, k}) * 4 > static_cast<int>(dense.size())) continue;
    try {
      Fit f = FitSamples(dense, all, d, k, false);
      if (!best || f.rms < best->rms) best = std::move(f);
      if (best->rms < 2e-4) break;
    } catch (const NumericalFailure&) {
      continue;
    }
  }
  if (!best) throw NumericalFailure("the separable level cannot be sampled densely enough");
  *dense_out = std::move(dense);
  return *best;
}

}  // namespace

std::optional<model::FramePhotometry> FitFramePhotometry(
    const detect::CaptureManifest& manifest, const model::CameraModel& m,
    const FramePhotometryOptions& options, std::string* why,
    const detect::ManifestDetection* detections) {
  auto fail = [&](const std::string& reason) {
    if (why) *why = reason;
    return std::nullopt;
  };
  const Sources sources = FindSources(manifest, m, detections);
  const std::vector<Flat>& flats = sources.flats;
  const std::vector<Sample>& white = sources.white;
  if (flats.empty() && white.empty()) {
    return fail(
        "no flats tied to the views (a flat needs the \"pose\" of its view) and no white gaps "
        "sampled");
  }
  if (sources.levels.size() < 2)
    return fail(
        "flats or white gaps at one level only; the level inverse needs two levels or more");
  std::vector<Sample> samples = SampleFlats(flats, m, SampleStep(flats, m, options));
  samples.insert(samples.end(), white.begin(), white.end());
  if (samples.size() < 200)
    return fail("too few unsaturated samples (" + std::to_string(samples.size()) + ")");
  const int level_count = static_cast<int>(sources.levels.size());
  const int excluded = ExcludeGrossOutliers(&samples);
  double best = 0;
  const auto choice = ChooseLevelModel(samples, level_count, options, &best);
  if (!choice)
    return fail("the flat samples cannot support a level polynomial of the lowest degrees");
  model::FramePhotometry out;
  const std::vector<bool> all(samples.size(), true);
  const double level_min = *sources.levels.begin(), level_max = *sources.levels.rbegin();
  if (choice->separable) {
    std::vector<Sample> dense;
    const Fit level = JointOf(FitSeparableLevel(samples, all, choice->d, choice->k), samples,
                              level_min, level_max, &dense);
    out.level = level.component;
    // Its statistics on the samples, not on the separable level's samples it was fitted to.
    const ComponentLevel level_of(out.level);
    double sum2 = 0, worst = 0;
    for (const Sample& x : samples) {
      const double r = level_of(x) - x.level;
      sum2 += r * r, worst = std::max(worst, std::abs(r));
    }
    out.level.stats.observations = static_cast<int>(samples.size());
    out.level.stats.rms = std::sqrt(sum2 / static_cast<double>(samples.size()));
    out.level.stats.max = worst;
    out.intensity = FitSamples(dense, std::vector<bool>(dense.size(), true),
                               level.component.degrees[0], 4, true)
                        .component;
  } else {
    out.level = FitSamples(samples, all, choice->d, choice->k, false).component;
    out.intensity =
        FitSamples(samples, all, choice->d, std::min(5, level_count - 1), true).component;
  }
  out.structure = choice->separable ? "separable" : "joint";
  out.level.loo_rms = best;
  out.level.stats.loo_rms = best;
  out.level_rms = RelativeError(out.level, samples, all);
  out.level_noise_rms = SampleScatter(out.level, samples);
  out.level_cv_rms = best;
  out.samples = static_cast<int>(samples.size());
  out.flats = static_cast<int>(flats.size());
  out.white_samples = static_cast<int>(white.size());
  out.excluded = excluded;
  out.intensity_min = out.level_min = std::numeric_limits<double>::infinity();
  out.intensity_max = out.level_max = -std::numeric_limits<double>::infinity();
  for (const Sample& s : samples) {
    out.intensity_min = std::min(out.intensity_min, s.intensity),
    out.intensity_max = std::max(out.intensity_max, s.intensity);
    out.level_min = std::min(out.level_min, s.level),
    out.level_max = std::max(out.level_max, s.level);
  }
  return out;
}

void AddFramePhotometry(const detect::CaptureManifest& manifest,
                        const detect::ManifestDetection& detections, CameraCalibration* c,
                        const std::function<void(const std::string&)>& progress) {
  if (manifest.path.empty()) {
    c->photometry_note = "a corners file has no intensities";
    return;
  }
  if (progress) progress("fitting the photometry over the frame");
  c->model.photometry =
      FitFramePhotometry(manifest, c->model, {}, &c->photometry_note, &detections);
}

}  // namespace orthocal::camera
