#include "orthocal/detect/capture_manifest.h"

#include <cmath>
#include <filesystem>

#include <nlohmann/json.hpp>

#include "orthocal/core/error.h"
#include "orthocal/io/atomic_file.h"

namespace orthocal::detect {
namespace {

using Json = nlohmann::json;
namespace fs = std::filesystem;

std::vector<ManifestImage> ReadList(const Json& j, const char* key, const std::string& source,
                                    const fs::path& base, int* with_level) {
  std::vector<ManifestImage> out;
  if (!j.contains(key)) return out;
  if (!j.at(key).is_array()) throw InputError(source + ": '" + key + "' must be a list");
  int index = 0;
  for (const Json& item : j.at(key)) {
    const std::string where = source + ": " + key + "[" + std::to_string(index++) + "]";
    if (!item.is_object() || !item.contains("image") || !item.at("image").is_string()) {
      throw InputError(where + " needs an \"image\" path");
    }
    ManifestImage m;
    m.name = item.at("image").get<std::string>();
    m.path = (base / m.name).lexically_normal().string();
    if (item.contains("level")) {
      const Json& l = item.at("level");
      if (!l.is_number() || !std::isfinite(l.get<double>()) || l.get<double>() < 0) {
        throw InputError(where + ".level must be a finite number >= 0 (relative radiance)");
      }
      m.level = l.get<double>();
      ++*with_level;
    }
    out.push_back(m);
  }
  return out;
}

}  // namespace

const ManifestImage* CaptureManifest::FlatAt(double level) const {
  for (const ManifestImage& f : flats) {
    if (f.level == level) return &f;
  }
  return nullptr;
}

CaptureManifest LoadManifest(const std::string& path) {
  Json j;
  try {
    j = Json::parse(io::ReadFile(path));
  } catch (const Json::parse_error& e) {
    throw InputError(path + ": not valid JSON (" + std::string(e.what()) + ")");
  }
  if (!j.is_object()) throw InputError(path + ": a manifest must be a JSON object");
  const fs::path base = fs::path(path).parent_path();
  CaptureManifest m;
  m.path = path;
  if (!j.contains("target")) throw InputError(path + ": missing 'target' (a spec file or an inline spec)");
  if (j.at("target").is_string()) {
    m.target = target::LoadTargetSpec((base / j.at("target").get<std::string>()).string());
  } else {
    m.target = target::ParseTargetSpec(j.at("target").dump(), path + ": target");
  }
  int with_level = 0, flat_levels = 0;
  m.captures = ReadList(j, "captures", path, base, &with_level);
  m.flats = ReadList(j, "flats", path, base, &flat_levels);
  if (m.captures.empty()) throw InputError(path + ": 'captures' must list at least one image");
  if (with_level != 0 && with_level != static_cast<int>(m.captures.size())) {
    throw InputError(path + ": some captures have a level and some do not; give every capture its "
                     "level, or none for a single-level set");
  }
  m.levels_given = with_level != 0;
  if (j.contains("poses")) {
    const Json& poses = j.at("poses");
    if (!poses.is_string() || (poses != "single" && poses != "multi")) {
      throw InputError(path + ": 'poses' must be \"single\" (every capture one pose, the default) or \"multi\" "
                       "(one board pose per capture, for compare's classical solvers)");
    }
    m.multi_pose = poses == "multi";
  }
  if (flat_levels != static_cast<int>(m.flats.size())) {
    throw InputError(path + ": every flat needs its level (0 for a dark frame)");
  }
  return m;
}

}  // namespace orthocal::detect
