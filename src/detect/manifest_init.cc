#include "orthocal/detect/manifest_init.h"

#include <fnmatch.h>
#include <glob.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <optional>
// GCC 12 at -O1 (the sanitizer build) warns that std::regex's own std::function members "may be
// used uninitialized", a known false positive inside <regex>; the whole file, as the templates are
// instantiated at its end.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif
#include <regex>

#include <nlohmann/json.hpp>

#include "orthocal/core/error.h"
#include "orthocal/core/robust_statistics.h"
#include "orthocal/detect/board_detector.h"
#include "orthocal/io/exif.h"
#include "orthocal/io/image_io.h"
#include "orthocal/target/board_geometry.h"
#include "orthocal/target/target_spec.h"

namespace orthocal::detect {
namespace {

namespace fs = std::filesystem;
using Json = nlohmann::ordered_json;

bool IsImage(const fs::path& p) {
  std::string e = p.extension().string();
  std::transform(e.begin(), e.end(), e.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  for (const char* x : {".png", ".jpg", ".jpeg", ".tif", ".tiff", ".bmp", ".pgm", ".ppm", ".pnm"}) {
    if (e == x) return true;
  }
  return false;
}

bool Matches(const std::string& glob, const fs::path& p) {
  return fnmatch(glob.c_str(), p.filename().string().c_str(), FNM_CASEFOLD) == 0;
}

// The images the inputs name, absolute, sorted by file name (then path), without repeats.
std::vector<fs::path> Collect(const std::vector<std::string>& inputs) {
  std::vector<fs::path> files;
  for (const std::string& in : inputs) {
    std::error_code ec;
    if (fs::is_directory(in, ec)) {
      const size_t before = files.size();
      for (const auto& e : fs::recursive_directory_iterator(in, ec)) {
        if (e.is_regular_file(ec) && IsImage(e.path())) files.push_back(fs::absolute(e.path()));
      }
      if (files.size() == before)
        throw InputError(in +
                         ": no images in this folder or below it (png, jpg, tif, bmp, pgm/ppm)");
    } else if (fs::is_regular_file(in, ec)) {
      if (!IsImage(in)) throw InputError(in + ": not an image file (png, jpg, tif, bmp, pgm/ppm)");
      files.push_back(fs::absolute(in));
    } else {
      glob_t g{};
      const int r = glob(in.c_str(), 0, nullptr, &g);
      const size_t before = files.size();
      if (r == 0) {
        for (size_t i = 0; i < g.gl_pathc; ++i) {
          if (fs::is_regular_file(g.gl_pathv[i], ec) && IsImage(g.gl_pathv[i]))
            files.push_back(fs::absolute(g.gl_pathv[i]));
        }
      }
      globfree(&g);
      if (files.size() == before)
        throw InputError(in + ": no such folder or image, and no image matches it as a pattern");
    }
  }
  std::sort(files.begin(), files.end(), [](const fs::path& a, const fs::path& b) {
    return a.filename() != b.filename() ? a.filename() < b.filename() : a < b;
  });
  files.erase(std::unique(files.begin(), files.end()), files.end());
  return files;
}

// Relative to the manifest's folder where the file is inside it, else absolute.
std::string Relative(const fs::path& file, const fs::path& folder) {
  std::error_code ec;
  const fs::path r = fs::relative(file, folder, ec);
  return ec || r.empty() || r.string().rfind("..", 0) == 0 ? fs::weakly_canonical(file, ec).string()
                                                           : r.string();
}

std::string Number(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}

struct Entry {
  fs::path path;
  bool flat = false, dark = false;
  std::optional<double> level;
  std::string pose;
};

// The median distance the common corners moved between two detections, px; nullopt with fewer
// than 4 in common.
std::optional<double> MedianShift(const ImageDetection& a, const ImageDetection& b) {
  std::map<std::pair<int, int>, std::pair<double, double>> at;
  for (const auto& c : a.corners) at[{c.tag_id, c.corner}] = {c.pixel_x, c.pixel_y};
  std::vector<double> shifts;
  for (const auto& c : b.corners) {
    const auto it = at.find({c.tag_id, c.corner});
    if (it != at.end())
      shifts.push_back(std::hypot(c.pixel_x - it->second.first, c.pixel_y - it->second.second));
  }
  if (shifts.size() < 4) return std::nullopt;
  return UpperMedian(shifts);
}

// The options' regular expressions, after every option is checked.
struct Patterns {
  std::regex level, pose;
};

Patterns CheckOptions(const InitOptions& o) {
  const std::vector<std::string> level_modes = {"auto", "pattern", "exif", "one"};
  const std::vector<std::string> pose_modes = {"auto", "one", "multi", "pattern", "detect"};
  if (std::find(level_modes.begin(), level_modes.end(), o.levels) == level_modes.end()) {
    throw InputError("--levels '" + o.levels + "': give auto, pattern, exif or one");
  }
  if (std::find(pose_modes.begin(), pose_modes.end(), o.poses) == pose_modes.end()) {
    throw InputError("--poses '" + o.poses + "': give auto, one, multi, pattern or detect");
  }
  if (o.poses == "pattern" && o.pose_regex.empty())
    throw InputError("--poses pattern needs --pose-regex, e.g. 'view([0-9]+)'");
  if (!(o.pose_tolerance_px > 0) || !std::isfinite(o.pose_tolerance_px)) {
    throw InputError("--pose-tolerance must be a positive number of px");
  }
  Patterns p;
  try {
    p.level = std::regex(o.level_regex, std::regex::icase);
    if (!o.pose_regex.empty()) p.pose = std::regex(o.pose_regex, std::regex::icase);
  } catch (const std::regex_error&) {
    throw InputError(
        "--level-regex or --pose-regex is not a valid regular expression; give one with a group, "
        "e.g. "
        "'level_([0-9.]+)'");
  }
  if (o.target.empty())
    throw InputError("-t: give the target spec file (orthocal target writes one)");
  return p;
}

// The images sorted into captures and flats (dark frames among them).
struct Sorted {
  std::vector<Entry> entries;
  std::vector<Entry*> captures, flats;
};

// The level in an entry's file name, by `level_re`'s first group.
std::optional<double> LevelInName(const Entry& e, const std::regex& level_re) {
  std::smatch m;
  const std::string name = e.path.stem().string();
  if (!std::regex_search(name, m, level_re) || m.size() < 2) return std::nullopt;
  try {
    const double v = std::stod(m[1].str());
    return std::isfinite(v) && v >= 0 ? std::optional<double>(v) : std::nullopt;
  } catch (const std::exception&) {
    return std::nullopt;
  }
}

// Every entry's level, from the names, the EXIF exposure or one level, as `o.levels` says (auto:
// the first of these that every file has).
void AssignLevels(const InitOptions& o, const std::regex& level_re, Sorted& s, InitResult& result) {
  std::vector<Entry>& entries = s.entries;
  std::string mode = o.levels;
  if (mode == "auto" || mode == "pattern") {
    bool all = true;
    for (Entry& e : entries) {
      if (!e.dark) all &= LevelInName(e, level_re).has_value();
    }
    if (all)
      mode = "pattern";
    else if (mode == "pattern") {
      for (Entry& e : entries) {
        if (!e.dark && !LevelInName(e, level_re)) {
          throw InputError(e.path.filename().string() + ": --level-regex '" + o.level_regex +
                           "' finds no level in the name; give a regex whose first group is the "
                           "level, or --levels exif/one");
        }
      }
    }
  }
  std::map<const Entry*, io::ExifExposure> exif;
  if (mode == "auto" || mode == "exif") {
    bool all = true;
    for (Entry& e : entries) {
      if (e.dark) continue;
      exif[&e] = io::ReadExifExposure(e.path.string());
      all &= exif[&e].exposure_s.has_value();
    }
    if (all)
      mode = "exif";
    else if (mode == "exif") {
      for (Entry& e : entries) {
        if (!e.dark && !exif[&e].exposure_s) {
          throw InputError(e.path.filename().string() +
                           ": no EXIF exposure time; --levels exif needs JPEG or TIFF files "
                           "from the camera, or use --levels pattern / one");
        }
      }
    } else {
      mode = "one";
    }
  }
  if (mode == "pattern") {
    for (Entry& e : entries) e.level = e.dark ? 0.0 : *LevelInName(e, level_re);
    result.decisions.push_back("levels: from the file names (--level-regex " + o.level_regex + ")");
  } else if (mode == "exif") {
    bool iso_everywhere = true;
    for (Entry* e : s.captures) iso_everywhere &= exif[e].iso.has_value();
    for (Entry* e : s.flats) iso_everywhere &= e->dark || exif[e].iso.has_value();
    auto exposure = [&](const Entry* e) {
      return *exif[e].exposure_s * (iso_everywhere ? *exif[e].iso : 1.0);
    };
    double top = 0;
    for (const Entry* e : s.captures) top = std::max(top, exposure(e));
    for (Entry& e : entries) {
      // Rounded to 6 digits: 1/60 s against 1/30 s is 0.5, not 0.49999999.
      e.level = e.dark ? 0.0 : std::stod(Number(exposure(&e) / top));
    }
    result.decisions.push_back(std::string("levels: EXIF exposure time") +
                               (iso_everywhere ? " x ISO" : " (no ISO in every file)") +
                               ", relative to the brightest capture (" + Number(top) +
                               (iso_everywhere ? " s x ISO" : " s") + " = level 1)");
  } else {
    for (Entry& e : entries) e.level = e.dark ? std::optional<double>(0.0) : std::nullopt;
    result.decisions.push_back(
        "levels: one level for every capture (no level in the names, no EXIF exposure; "
        "give --levels pattern or exif to change that)");
  }
}

// Poses by detection: consecutive captures whose corners moved by at most the tolerance share
// a pose.
void PosesByDetection(const target::TargetSpec& spec, const InitOptions& o,
                      const std::vector<Entry*>& captures,
                      const std::function<void(int, int)>& progress, InitResult& result) {
  const target::BoardGeometry board(spec);
  const BoardDetector detector(board);
  std::vector<ImageDetection> found;
  for (size_t i = 0; i < captures.size(); ++i) {
    if (progress) progress(static_cast<int>(i), static_cast<int>(captures.size()));
    found.push_back(detector.Detect(io::ReadGrayImage(captures[i]->path.string())));
  }
  if (progress) progress(static_cast<int>(captures.size()), static_cast<int>(captures.size()));
  int id = 0;
  double widest_same = 0;
  for (size_t i = 0; i < captures.size(); ++i) {
    if (found[i].corners.empty()) {
      result.decisions.push_back("warning: no board found in " +
                                 captures[i]->path.filename().string() +
                                 "; it is given a pose of its own");
    }
    std::optional<double> shift = i > 0 ? MedianShift(found[i - 1], found[i]) : std::nullopt;
    if (i > 0 && shift && *shift <= o.pose_tolerance_px) {
      widest_same = std::max(widest_same, *shift);
    } else if (i > 0) {
      ++id;
    }
    captures[i]->pose = std::to_string(id);
  }
  result.decisions.push_back(
      "poses: by detection, consecutive captures whose corners moved by at most " +
      Number(o.pose_tolerance_px) + " px (median) share a pose: " + std::to_string(id + 1) +
      " pose(s); the largest shift within one was " + Number(widest_same) + " px");
}

// Every capture's pose as `o.poses` says; returns the mode taken (auto resolved).
std::string AssignPoses(const target::TargetSpec& spec, const InitOptions& o,
                        const std::regex& pose_re, const std::vector<Entry*>& captures,
                        const std::function<void(int, int)>& progress, InitResult& result) {
  std::string poses = o.poses;
  if (poses == "auto") poses = captures.size() > 1 ? "detect" : "one";
  if (poses == "pattern") {
    for (Entry* e : captures) {
      std::smatch m;
      const std::string name = e->path.stem().string();
      if (!std::regex_search(name, m, pose_re) || m.size() < 2) {
        throw InputError(e->path.filename().string() + ": --pose-regex '" + o.pose_regex +
                         "' finds no pose id in the name");
      }
      e->pose = m[1].str();
    }
    result.decisions.push_back("poses: from the file names (--pose-regex " + o.pose_regex + ")");
  } else if (poses == "detect") {
    PosesByDetection(spec, o, captures, progress, result);
  } else if (poses == "multi") {
    result.decisions.push_back("poses: every capture is a view of its own (\"poses\": \"multi\")");
  } else {
    result.decisions.push_back("poses: one pose for every capture");
  }
  return poses;
}

// The manifest's text, and the summary lines of what it holds.
void WriteManifest(const InitOptions& o, const std::string& manifest_path, const Sorted& s,
                   const std::string& poses, bool write_poses, InitResult& result) {
  const fs::path folder = fs::absolute(manifest_path).parent_path();
  Json m;
  m["target"] = Relative(fs::absolute(o.target), folder);
  if (poses == "multi") m["poses"] = "multi";
  Json caps = Json::array(), fl = Json::array();
  std::map<double, int> per_level;
  for (const Entry* e : s.captures) {
    Json c = {{"image", Relative(e->path, folder)}};
    if (e->level) c["level"] = *e->level;
    if (write_poses) c["pose"] = e->pose;
    caps.push_back(c);
    ++per_level[e->level.value_or(1.0)];
  }
  for (const Entry* e : s.flats) {
    Json f = {{"image", Relative(e->path, folder)}, {"level", e->level.value_or(1.0)}};
    fl.push_back(f);
  }
  m["captures"] = caps;
  if (!fl.empty()) m["flats"] = fl;
  result.manifest_json = m.dump(2) + "\n";
  result.captures = static_cast<int>(s.captures.size());
  result.flats = static_cast<int>(s.flats.size());
  std::string levels;
  for (const auto& [l, n] : per_level)
    levels += (levels.empty() ? "" : ", ") + Number(l) + " x" + std::to_string(n);
  result.decisions.push_back("captures: " + std::to_string(s.captures.size()) + " at level(s) " +
                             levels);
  int darks = 0;
  for (const Entry* e : s.flats) darks += e->dark;
  std::string flat_levels;
  for (const Entry* e : s.flats) {
    if (!e->dark) flat_levels += (flat_levels.empty() ? "" : ", ") + Number(e->level.value_or(1.0));
  }
  result.decisions.push_back(
      "flats: " + std::to_string(s.flats.size() - darks) +
      (flat_levels.empty() ? "" : " at " + flat_levels) + " (names matching " + o.flat_glob +
      "); dark frames: " + std::to_string(darks) + " (names matching " + o.dark_glob + ")");
}

}  // namespace

InitResult InitManifest(const std::vector<std::string>& inputs, const std::string& manifest_path,
                        const InitOptions& o, const std::function<void(int, int)>& progress) {
  const Patterns patterns = CheckOptions(o);
  const target::TargetSpec spec = target::LoadTargetSpec(o.target);

  InitResult result;
  Sorted s;
  for (const fs::path& p : Collect(inputs)) {
    Entry e;
    e.path = p;
    e.dark = Matches(o.dark_glob, p);
    e.flat = !e.dark && Matches(o.flat_glob, p);
    s.entries.push_back(e);
  }
  for (Entry& e : s.entries) (e.dark || e.flat ? s.flats : s.captures).push_back(&e);
  if (s.captures.empty())
    throw InputError("no captures among the images given (every one matched --flats or --dark)");

  AssignLevels(o, patterns.level, s, result);
  const std::string poses = AssignPoses(spec, o, patterns.pose, s.captures, progress, result);
  std::map<std::string, int> pose_count;
  for (const Entry* e : s.captures) ++pose_count[e->pose];
  result.poses =
      poses == "multi" ? static_cast<int>(s.captures.size()) : static_cast<int>(pose_count.size());
  const bool write_poses = (poses == "pattern" || poses == "detect") && pose_count.size() > 1;
  if (poses == "detect" && pose_count.size() == 1)
    result.decisions.push_back("  (one pose: no pose ids written)");
  WriteManifest(o, manifest_path, s, poses, write_poses, result);
  return result;
}

}  // namespace orthocal::detect
