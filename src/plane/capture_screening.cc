#include "orthocal/plane/capture_screening.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <optional>
#include <set>

#include "orthocal/core/error.h"
#include "orthocal/core/fixed_text.h"
#include "orthocal/core/robust_statistics.h"

namespace orthocal::plane {
namespace {

std::string Level(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}

// Per capture: the median distance of its corners from the per-corner median over all captures
// (corners seen by at least three); nullopt for a capture with fewer than four such corners.
std::vector<std::optional<double>> PoseShifts(const detect::ManifestDetection& d) {
  std::map<int, std::vector<std::pair<int, Eigen::Vector2d>>> seen;  // tag · 4 + corner
  for (size_t c = 0; c < d.captures.size(); ++c) {
    for (const detect::DetectedCorner& k : d.captures[c].detection.corners) {
      seen[k.tag_id * 4 + k.corner].push_back(
          {static_cast<int>(c), Eigen::Vector2d(k.pixel_x, k.pixel_y)});
    }
  }
  std::vector<std::vector<double>> distances(d.captures.size());
  for (const auto& [key, obs] : seen) {
    if (obs.size() < 3) continue;
    std::vector<double> xs, ys;
    for (const auto& o : obs) xs.push_back(o.second.x()), ys.push_back(o.second.y());
    const Eigen::Vector2d median(Median(xs), Median(ys));
    for (const auto& o : obs)
      distances[static_cast<size_t>(o.first)].push_back((o.second - median).norm());
  }
  std::vector<std::optional<double>> out(d.captures.size());
  for (size_t c = 0; c < d.captures.size(); ++c) {
    if (distances[c].size() >= 4) out[c] = Median(distances[c]);
  }
  return out;
}

// Two captures: the median distance between the corners both show.
std::optional<double> PairShift(const detect::CaptureDetection& a,
                                const detect::CaptureDetection& b) {
  std::map<int, Eigen::Vector2d> at;
  for (const detect::DetectedCorner& k : a.detection.corners)
    at[k.tag_id * 4 + k.corner] = {k.pixel_x, k.pixel_y};
  std::vector<double> v;
  for (const detect::DetectedCorner& k : b.detection.corners) {
    const auto it = at.find(k.tag_id * 4 + k.corner);
    if (it != at.end()) v.push_back((it->second - Eigen::Vector2d(k.pixel_x, k.pixel_y)).norm());
  }
  if (v.size() < 4) return std::nullopt;
  return Median(v);
}

void ScreenPose(const detect::ManifestDetection& d, std::set<int>* excluded,
                std::vector<ExcludedCapture>* out) {
  const int n = static_cast<int>(d.captures.size());
  if (n < 2) return;
  if (n == 2) {
    const auto shift = PairShift(d.captures[0], d.captures[1]);
    if (shift && *shift > kMinPoseShiftPx) {
      throw InputError(
          d.manifest + ": " + d.captures[0].image + " and " + d.captures[1].image +
          " show the board " + Fixed(*shift, 1) +
          " px apart, but a manifest without poses is one fixed pose; recapture without "
          "moving, or give each its \"pose\" id");
    }
    return;
  }
  const std::vector<std::optional<double>> shifts = PoseShifts(d);
  std::vector<double> known;
  for (const auto& s : shifts) {
    if (s) known.push_back(*s);
  }
  if (known.size() < 3) return;
  const double tolerance = std::max(kMinPoseShiftPx, kPoseShiftOverMedian * Median(known));
  std::vector<int> moved;
  for (int c = 0; c < n; ++c) {
    if (shifts[static_cast<size_t>(c)] && *shifts[static_cast<size_t>(c)] > tolerance)
      moved.push_back(c);
  }
  if (moved.empty()) return;
  if (2 * moved.size() >= known.size()) {
    throw InputError(d.manifest + ": " + std::to_string(moved.size()) + " of " +
                     std::to_string(known.size()) + " captures show the board more than " +
                     Fixed(tolerance, 1) + " px from where the others do (" +
                     d.captures[static_cast<size_t>(moved[0])].image + " by " +
                     Fixed(*shifts[static_cast<size_t>(moved[0])], 1) +
                     " px): the board or camera moved; recapture without moving, or give each pose "
                     "its \"pose\" id");
  }
  for (int c : moved) {
    excluded->insert(c);
    out->push_back({d.captures[static_cast<size_t>(c)].image,
                    "its corners lie " + Fixed(*shifts[static_cast<size_t>(c)], 1) +
                        " px (median) from where the other captures "
                        "show them (they agree within " +
                        Fixed(Median(known), 2) + " px): another pose in a single-pose set"});
  }
}

// The level check, on the captures not yet excluded that have a white level.
void ScreenLevels(const detect::ManifestDetection& d, std::set<int>* excluded,
                  std::vector<ExcludedCapture>* out) {
  std::map<double, std::vector<int>> by_level;
  for (int c = 0; c < static_cast<int>(d.captures.size()); ++c) {
    if (!excluded->count(c) && d.captures[static_cast<size_t>(c)].white_level)
      by_level[d.captures[static_cast<size_t>(c)].level].push_back(c);
  }
  if (by_level.empty()) return;
  const double full = d.captures.front().bit_depth == 16 ? 65535.0 : 255.0;
  auto white = [&](int c) { return *d.captures[static_cast<size_t>(c)].white_level; };
  auto tolerance = [&](double b) { return std::max(kLevelBrightnessTolerance * b, 0.01 * full); };
  auto describe = [&](int c) {
    const detect::CaptureDetection& k = d.captures[static_cast<size_t>(c)];
    return k.image + " (level " + Level(k.level) + ", white gaps " + Fixed(white(c), 1) + " DN)";
  };
  auto exclude = [&](int c, const std::string& why) {
    excluded->insert(c);
    for (auto& [level, members] : by_level)
      members.erase(std::remove(members.begin(), members.end(), c), members.end());
    out->push_back({d.captures[static_cast<size_t>(c)].image, why + "; is its level right?"});
  };
  // The median white level of a level's captures.
  auto level_white = [&](const std::vector<int>& members) {
    std::vector<double> v;
    for (int c : members) v.push_back(white(c));
    return Median(v);
  };
  // Is brightness b at `level` in order with the other levels' captures?
  auto in_order = [&](double level, double b) {
    for (const auto& [other, members] : by_level) {
      if (members.empty() || other == level) continue;
      const double w = level_white(members);
      if (other < level && b < w - tolerance(w)) return false;
      if (other > level && b > w + tolerance(w)) return false;
    }
    return true;
  };
  // 1. Within a level.
  for (auto& [level, members] : by_level) {
    if (members.size() >= 3) {
      const double m = level_white(members);
      for (int c : std::vector<int>(members)) {
        if (std::abs(white(c) - m) > tolerance(m)) {
          exclude(c, "its white gaps read " + Fixed(white(c), 1) +
                         " DN, but the other captures at level " + Level(level) + " read " +
                         Fixed(m, 1) + " DN");
        }
      }
    } else if (members.size() == 2) {
      const int a = members[0], b = members[1];
      if (std::abs(white(a) - white(b)) <= tolerance(std::max(white(a), white(b)))) continue;
      const bool a_fits = in_order(level, white(a)), b_fits = in_order(level, white(b));
      if (a_fits == b_fits) {
        throw InputError(d.manifest + ": " + describe(a) + " and " + describe(b) +
                         " differ by more than 5 %; one of them is at another level: check the "
                         "levels in the manifest");
      }
      const int bad = a_fits ? b : a;
      exclude(bad, "its white gaps read " + Fixed(white(bad), 1) +
                       " DN, out of order with the other levels, and the other capture at level " +
                       Level(level) + " reads " + Fixed(white(a_fits ? a : b), 1) + " DN");
    }
  }
  // 2. Across levels: level medians in order; a level that alone breaks the order is excluded
  // when it has one capture, else the set is refused.
  std::vector<double> levels;
  for (const auto& [level, members] : by_level) {
    if (!members.empty()) levels.push_back(level);
  }
  auto breaks = [&](double skip) {
    std::vector<std::pair<double, double>> v;
    for (double l : levels) {
      if (l != skip) v.push_back({l, level_white(by_level[l])});
    }
    for (size_t i = 0; i + 1 < v.size(); ++i) {
      for (size_t j = i + 1; j < v.size(); ++j) {
        if (v[j].second < v[i].second - tolerance(v[i].second))
          return std::make_optional(std::make_pair(v[i].first, v[j].first));
      }
    }
    return std::optional<std::pair<double, double>>();
  };
  const auto broken = breaks(-1);
  if (!broken) return;
  std::vector<double> culprits;
  for (double l : levels) {
    if (!breaks(l)) culprits.push_back(l);
  }
  if (culprits.size() == 1 && by_level[culprits[0]].size() == 1) {
    const int c = by_level[culprits[0]][0];
    exclude(c, "its white gaps read " + Fixed(white(c), 1) +
                   " DN, out of order with the captures at the other levels");
    return;
  }
  const int a = by_level[broken->first][0], b = by_level[broken->second][0];
  throw InputError(
      d.manifest + ": " + describe(a) + " is brighter than " + describe(b) +
      ", at a higher level; one of their levels is wrong: check the levels in the manifest");
}

// Flats with clipped samples: their levels' corner intensities are dropped.
void ScreenFlats(detect::ManifestDetection* d, std::vector<std::string>* notes) {
  std::set<std::string> said;
  for (detect::CaptureDetection& c : d->captures) {
    if (c.intensity_source != "flat" || c.detection.corners.empty()) continue;
    const double sampled =
        detect::kFlatWindowPixels * static_cast<double>(c.detection.corners.size());
    const double fraction = c.intensity_excluded / sampled;
    if (fraction <= kMaxFlatClippedFraction) continue;
    for (detect::DetectedCorner& k : c.detection.corners)
      k.intensity.reset(), k.dark_intensity.reset();
    const std::string flat = c.flat.empty() ? "the flat at level " + Level(c.level) : c.flat;
    if (said.insert(flat).second) {
      notes->push_back(flat + " is saturated: " + Fixed(100 * fraction, 0) +
                       " % of the pixels sampled at the corners are at full scale or 0 "
                       "(at most " +
                       Fixed(100 * kMaxFlatClippedFraction, 0) + " % are taken), so level " +
                       Level(c.level) +
                       " is left out of the intensity fit; lower the exposure of that flat");
    }
  }
}

void NoteCoverage(const detect::ManifestDetection& d, std::vector<std::string>* notes) {
  if (d.target.is_checkered() || d.target.is_points()) return;
  std::set<int> seen;
  for (const detect::CaptureDetection& c : d.captures) {
    for (const detect::DetectedCorner& k : c.detection.corners) seen.insert(k.tag_id);
  }
  std::string missing;
  int count = 0;
  for (int id = d.target.first_id; id < d.target.first_id + d.target.tag_count(); ++id) {
    if (seen.count(id)) continue;
    if (count++ < 12) missing += (missing.empty() ? "" : ", ") + std::to_string(id);
  }
  if (count == 0) return;
  notes->push_back(std::to_string(count) + " of " + std::to_string(d.target.tag_count()) +
                   " tags are in no capture (ids " + missing + (count > 12 ? ", …" : "") +
                   "; occluded, out of view or not found): the maps there are "
                   "interpolated from the tags around them, or extrapolated at the board's edge");
}

// Flats for some captures but not others would silently take the brightness from the white gaps
// for all: refused.
void CheckFlatsCoverEveryLevel(const detect::ManifestDetection& d) {
  std::set<double> flat_levels;
  for (const detect::CaptureDetection& c : d.captures) {
    if (c.intensity_source == "flat") flat_levels.insert(c.level);
  }
  if (flat_levels.empty()) return;
  for (const detect::CaptureDetection& c : d.captures) {
    if (c.intensity_source == "flat") continue;
    std::string levels;
    for (double l : flat_levels) levels += (levels.empty() ? "" : ", ") + Level(l);
    throw InputError(d.manifest + ": " + c.image + " is at level " + Level(c.level) +
                     ", which has no flat, but the other captures' "
                     "levels have flats (" +
                     levels + "); give a flat at level " + Level(c.level) + ", or check its level");
  }
}

}  // namespace

Screening ScreenCaptures(const detect::ManifestDetection& detections) {
  Screening s;
  std::set<int> excluded;
  CheckFlatsCoverEveryLevel(detections);
  ScreenPose(detections, &excluded, &s.excluded);
  ScreenLevels(detections, &excluded, &s.excluded);
  s.kept = detections;
  s.kept.captures.clear();
  for (int c = 0; c < static_cast<int>(detections.captures.size()); ++c) {
    if (!excluded.count(c)) s.kept.captures.push_back(detections.captures[static_cast<size_t>(c)]);
  }
  ScreenFlats(&s.kept, &s.notes);
  NoteCoverage(s.kept, &s.notes);
  return s;
}

}  // namespace orthocal::plane
