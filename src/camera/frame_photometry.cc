#include "orthocal/camera/frame_photometry.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <functional>
#include <limits>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <tuple>
#include <type_traits>
#include <utility>
#include <vector>

#include "orthocal/core/error.h"
#include "orthocal/core/model_selection.h"
#include "orthocal/core/parallel_for.h"
#include "orthocal/core/robust_statistics.h"
#include "orthocal/core/scattered_fit.h"
#include "photometry_physics.h"
#include "photometry_samples.h"

namespace orthocal::camera {
namespace {

using Sample = PhotometrySample;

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

// Gross outliers first (a white-gap sample that caught some ink, a flat pixel at the board's
// edge): relative residuals beyond 6 robust sigmas of a separable fit (pixel degree 4, log
// intensity degree 2: the physics, right at any number of levels), in two rounds; a round that
// would drop half the samples is taken back. The probe is first a gamma curve over a
// vignetting of degree 2 and then fitted again on the samples within 3 robust sigmas of that: a
// few samples of ink sit alone at low intensities, where a free response could bend to them.
// Returns how many were excluded.
int ExcludeGrossOutliers(std::vector<Sample>* samples) {
  auto mark = [&](std::vector<Sample>* s) {
    std::vector<bool> use(s->size(), true);
    std::vector<double> relative(s->size());
    double sigma = 0;
    for (int pass = 0; pass < 2; ++pass) {
      SeparableLevel probe;
      try {
        probe = pass == 0 ? FitSeparableLevel(*s, use, 2, 1) : FitSeparableLevel(*s, use, 4, 2);
      } catch (const NumericalFailure&) {
        if (pass == 0) return 0;  // too few samples for the probe: none can be judged
        break;                    // the first pass's residuals stand
      }
      for (size_t i = 0; i < s->size(); ++i) {
        const Sample& x = (*s)[i];
        relative[i] = (probe.Level(x.x, x.y, x.intensity) - x.level) / x.level;
      }
      sigma = MadSigma(relative);
      for (size_t i = 0; i < s->size(); ++i) use[i] = std::abs(relative[i]) <= 3 * sigma;
    }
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

// The number of terms of a level model.
int TermsOf(const LevelChoice& c) {
  return c.separable ? SeparableTerms(c.d, c.k) : (c.d + 1) * (c.d + 2) / 2 * (c.k + 1);
}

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
  // many intensities: degrees 1 (a gamma curve) to 3, and at most the number of levels. Two
  // levels tie the response across the gap between their intensities only through how far
  // vignetting spreads each (Grossberg and Nayar's ambiguity: a response plus any function
  // periodic in the levels' log ratio fits them as well); a cubic can follow such a wave, and
  // the noise in the intensities, which the fit takes as exact, then bends it by about 1 %
  // between the levels (on testdata/scenes/photometry_two_levels_30.json; a quadratic 0.17 %).
  std::vector<int> ks, separable_ks;
  if (options.intensity_degree) {
    ks = separable_ks = {*options.intensity_degree};
  } else {
    for (int k = 1; k <= std::max(1, std::min(3, level_count - 2)); ++k) ks.push_back(k);
    for (int k = 1; k <= std::min(3, level_count); ++k) separable_ks.push_back(k);
  }
  using Key = std::tuple<int, int, int>;  // separable first (0), joint (1); d; k
  auto terms_of = [](const Key& key) {
    const auto [kind, d, k] = key;
    return TermsOf({kind == 0, d, k});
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
  // Every candidate's held-out error, two at a time (one per core), kept in this order.
  std::vector<Key> candidates;
  for (int kind = 0; kind < 2; ++kind) {
    for (int d : ds) {
      for (int k : kind == 0 ? separable_ks : ks) {
        if (terms_of({kind, d, k}) * 4 <= static_cast<int>(samples.size()))
          candidates.push_back({kind, d, k});
      }
    }
  }
  std::vector<std::optional<double>> errors(candidates.size());
  ParallelFor(static_cast<int>(candidates.size()), [&](int i) {
    const auto [kind, d, k] = candidates[static_cast<size_t>(i)];
    try {
      errors[static_cast<size_t>(i)] =
          kind == 0 ? held_out_in(kSeparableFolds, separable_of(d, k))
                    : held_out_in(2, [&, d = d, k = k](const std::vector<bool>& use) {
                        return FitSamples(samples, use, d, k, false).component;
                      });
    } catch (const NumericalFailure&) {
      // a fold cannot support these degrees
    }
  });
  std::vector<std::pair<Key, double>> scores[2];
  for (size_t i = 0; i < candidates.size(); ++i) {
    if (errors[i]) scores[std::get<0>(candidates[i])].push_back({candidates[i], *errors[i]});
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

// Whether the response between two levels goes unmeasured: with two levels only, vignetting
// spreads each level's intensities over a stretch of log intensity (from its darkest 2 % to its
// brightest 2 %) where the response's shape is seen; between the two stretches it is only
// interpolated, by the structure's curve. Where that gap is wider than the two stretches
// together, the curve there is assumed rather than measured (a response bent between the
// levels, as a gamma is not, is then missed by several per cent).
bool ResponseAssumed(const std::vector<Sample>& samples, const std::set<double>& levels) {
  if (levels.size() != 2) return false;
  std::vector<double> lower, upper;
  for (const Sample& x : samples)
    (x.level == *levels.begin() ? lower : upper).push_back(std::log(x.intensity));
  if (lower.empty() || upper.empty()) return true;
  auto quantile = [](std::vector<double> v, double q) {
    const auto k = static_cast<std::ptrdiff_t>(q * static_cast<double>(v.size() - 1));
    std::nth_element(v.begin(), v.begin() + k, v.end());
    return v[static_cast<size_t>(k)];
  };
  const double lo1 = quantile(lower, 0.02), hi1 = quantile(lower, 0.98);
  const double lo2 = quantile(upper, 0.02), hi2 = quantile(upper, 0.98);
  return lo2 - hi1 > (hi1 - lo1) + (hi2 - lo2);
}

// The chosen level model fitted to the samples `use` selects, as a function of a sample.
std::function<double(const Sample&)> LevelModelOn(const std::vector<Sample>& samples,
                                                  const std::vector<bool>& use,
                                                  const LevelChoice& c) {
  if (c.separable) {
    auto s = std::make_shared<const SeparableLevel>(FitSeparableLevel(samples, use, c.d, c.k));
    return [s](const Sample& x) { return s->Level(x.x, x.y, x.intensity); };
  }
  auto component = std::make_shared<const model::ModelComponent>(
      FitSamples(samples, use, c.d, c.k, false).component);
  return [component](const Sample& x) { return ComponentLevel(*component)(x); };
}

// The cells of ModelLevelError's bias, as a fraction of the frame's longer side: the size over
// which a structure's misfit (a vignetting one degree short) is one.
constexpr double kLevelErrorCell = 1.0 / 6;

// The model's own level error against the true levels, as calibrate prints it, from two parts
// that the held-out RMS mixes with what is the samples' own (their noise, and each capture's
// bias: the blur of the ink into a white gap, which depends on the view's scale), and which a
// difference of two nearly equal RMS figures (held out less scatter) cannot separate on a noisy
// camera:
//  * the variance the samples' errors leave in the model: the noise σ over the n samples
//    through its p terms, σ² p / n, and the captures' biases σ_c (the scatter of a capture's
//    mean residual beyond its noise) over the N captures, σ_c² min(1, p / N);
//  * its bias, where its structure cannot follow the truth: the mean product of the relative
//    residuals of two samples at one level in one cell of the frame (`cell` px), one of an
//    even view held out from the model of the odd views and one of an odd view held out from
//    that of the even ones. The samples' own errors and the two models' variances are
//    independent from one to the other and average out of the product; a bias is common to both.
double ModelLevelError(const std::vector<Sample>& samples, const LevelChoice& choice,
                       const std::function<double(const Sample&)>& level_of, double scatter,
                       double cell) {
  // The captures' biases.
  std::map<std::pair<int, double>, std::pair<double, int>> captures;  // (view, level)
  for (const Sample& x : samples) {
    auto& [sum, count] = captures[{x.view, x.level}];
    sum += (level_of(x) - x.level) / x.level, ++count;
  }
  double mean_square = 0, noise_share = 0;
  for (const auto& [capture, sc] : captures) {
    mean_square += std::pow(sc.first / sc.second, 2);
    noise_share += scatter * scatter / sc.second;
  }
  const double n_captures = static_cast<double>(captures.size());
  const double capture_variance = std::max(0.0, (mean_square - noise_share) / n_captures);
  const double p = TermsOf(choice);
  const double variance = scatter * scatter * p / static_cast<double>(samples.size()) +
                          capture_variance * std::min(1.0, p / n_captures);
  // The bias, by the two folds' cross products.
  std::vector<double> residual(samples.size());
  for (int fold = 0; fold < 2; ++fold) {
    std::vector<bool> in(samples.size());
    for (size_t i = 0; i < samples.size(); ++i) in[i] = samples[i].view % 2 != fold;
    try {
      const auto held_out = LevelModelOn(samples, in, choice);
      for (size_t i = 0; i < samples.size(); ++i) {
        if (!in[i]) residual[i] = (held_out(samples[i]) - samples[i].level) / samples[i].level;
      }
    } catch (const NumericalFailure&) {
      return std::sqrt(variance);  // a half cannot support the model: its bias is not seen
    }
  }
  std::map<std::tuple<double, long, long>, std::array<std::pair<double, double>, 2>> cells;
  for (size_t i = 0; i < samples.size(); ++i) {
    const Sample& x = samples[i];
    auto& [sum, count] = cells[{x.level, std::lround(std::floor(x.x / cell)),
                                std::lround(std::floor(x.y / cell))}][x.view % 2];
    sum += residual[i], count += 1;
  }
  double products = 0, pairs = 0;
  for (const auto& [key, folds] : cells) {
    products += folds[0].first * folds[1].first;
    pairs += folds[0].second * folds[1].second;
  }
  const double bias2 = pairs > 0 ? std::max(0.0, products / pairs) : 0.0;
  return std::sqrt(variance + bias2);
}

// Held out by level: each inner level's samples (neither the lowest nor the highest) against the
// chosen structure fitted without that level, with its degree in intensity capped as for one
// level fewer; the relative RMS over those levels with the samples' scatter taken out. It asks
// what the model makes of a level between the captured ones, across twice the gap the
// calibration has. nullopt with fewer than three levels or where a fit fails.
std::optional<double> HeldOutByLevel(const std::vector<Sample>& samples,
                                     const std::set<double>& levels, LevelChoice choice,
                                     double scatter) {
  if (levels.size() < 3) return std::nullopt;
  const int fewer = static_cast<int>(levels.size()) - 1;
  choice.k = std::min(choice.k, choice.separable ? std::min(3, fewer) : std::max(1, fewer - 2));
  double sum = 0;
  int count = 0;
  try {
    for (auto l = std::next(levels.begin()); l != std::prev(levels.end()); ++l) {
      std::vector<bool> in(samples.size());
      for (size_t i = 0; i < samples.size(); ++i) in[i] = samples[i].level != *l;
      const auto level_of = LevelModelOn(samples, in, choice);
      double sum2 = 0;
      int n = 0;
      for (size_t i = 0; i < samples.size(); ++i) {
        if (in[i]) continue;
        sum2 += std::pow((level_of(samples[i]) - samples[i].level) / samples[i].level, 2), ++n;
      }
      if (n == 0) continue;
      sum += std::max(0.0, sum2 / n - scatter * scatter), ++count;
    }
  } catch (const NumericalFailure&) {
    return std::nullopt;
  }
  if (count == 0) return std::nullopt;
  return std::sqrt(sum / count);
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
  auto terms = [](const std::pair<int, int>& dk) { return TermsOf({false, dk.first, dk.second}); };
  std::stable_sort(degrees.begin(), degrees.end(),
                   [&](const auto& a, const auto& b) { return terms(a) < terms(b); });
  degrees.erase(std::remove_if(
                    degrees.begin(), degrees.end(),
                    [&](const auto& dk) { return terms(dk) * 4 > static_cast<int>(dense.size()); }),
                degrees.end());
  // Two at a time (one per core), taken in order.
  std::optional<Fit> best;
  for (size_t first = 0; first < degrees.size() && !(best && best->rms < 2e-4); first += 2) {
    std::optional<Fit> fits[2];
    ParallelFor(static_cast<int>(std::min<size_t>(2, degrees.size() - first)), [&](int i) {
      const auto [d, k] = degrees[first + static_cast<size_t>(i)];
      try {
        fits[i] = FitSamples(dense, all, d, k, false);
      } catch (const NumericalFailure&) {
        // not these degrees
      }
    });
    for (std::optional<Fit>& f : fits) {
      if (!f || (best && best->rms < 2e-4)) continue;
      if (!best || f->rms < best->rms) best = std::move(f);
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
  const PhotometrySources sources = FindPhotometrySources(manifest, m, detections);
  const std::vector<PhotometryFlat>& flats = sources.flats;
  const std::vector<Sample>& white = sources.white;
  if (flats.empty() && white.empty()) {
    return fail(
        "no flats tied to the views (a flat needs the \"pose\" of its view) and no white gaps "
        "sampled");
  }
  if (sources.levels.size() < 2)
    return fail(
        "flats or white gaps at one level only; the level inverse needs two levels or more");
  std::vector<Sample> samples =
      SampleFlats(flats, m, PhotometrySampleStep(flats, m, options.step, options.max_samples));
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
  out.structure_pixel_degree = choice->d, out.structure_intensity_degree = choice->k;
  out.response_assumed = ResponseAssumed(samples, sources.levels);
  out.level.loo_rms = best;
  out.level.stats.loo_rms = best;
  out.level_rms = RelativeError(out.level, samples, all);
  out.level_noise_rms = SampleScatter(out.level, samples);
  out.level_cv_rms = best;
  out.level_error =
      ModelLevelError(samples, *choice, ComponentLevel(out.level), out.level_noise_rms,
                      kLevelErrorCell * std::max(m.width, m.height));
  out.level_cv_by_level = HeldOutByLevel(samples, sources.levels, *choice, out.level_noise_rms);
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
