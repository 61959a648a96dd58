#include "orthocal/detect/capture_manifest.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <set>
#include <tuple>

#include <nlohmann/json.hpp>

#include "orthocal/core/error.h"
#include "orthocal/io/atomic_file.h"
#include "orthocal/json/json_input.h"

namespace orthocal::detect {
namespace {

using Json = nlohmann::json;
namespace fs = std::filesystem;

std::vector<ManifestImage> ReadList(const Json& j, const char* key, const std::string& source,
                                    const fs::path& base, int* with_level, int* with_pose,
                                    int* with_camera) {
  std::vector<ManifestImage> out;
  if (!j.contains(key)) return out;
  if (!j.at(key).is_array()) throw InputError(source + ": '" + key + "' must be a list");
  int index = 0;
  for (const Json& item : j.at(key)) {
    const std::string where = source + ": " + key + "[" + std::to_string(index++) + "]";
    if (!item.is_object() || !item.contains("image") || !item.at("image").is_string()) {
      throw InputError(where + " needs an \"image\" path");
    }
    const json::Object fields(item, where, {"image", "level", "pose", "camera"});
    if (item.at("image").get<std::string>().empty())
      throw InputError(where + ".image is empty; give the image's path");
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
    if (item.contains("pose")) {
      const Json& p = item.at("pose");
      if (p.is_string() && !p.get<std::string>().empty()) {
        m.pose = p.get<std::string>();
      } else if (p.is_number_integer()) {
        m.pose = std::to_string(p.get<long long>());
      } else {
        throw InputError(
            where + ".pose must be a non-empty string or an integer (the id of the board pose)");
      }
      ++*with_pose;
    }
    if (item.contains("camera")) {
      const Json& c = item.at("camera");
      if (!c.is_string() || c.get<std::string>().empty())
        throw InputError(where + ".camera must be a non-empty string (the id of a rig's camera)");
      m.camera = c.get<std::string>();
      ++*with_camera;
    }
    out.push_back(m);
  }
  return out;
}

}  // namespace

const ManifestImage* CaptureManifest::FlatAt(double level, const std::string& pose,
                                             const std::string& camera) const {
  const ManifestImage* shared = nullptr;
  for (const ManifestImage& f : flats) {
    if (f.level != level || f.camera != camera) continue;
    if (!pose.empty() && f.pose == pose) return &f;
    if (f.pose.empty() && !shared) shared = &f;
  }
  return shared;
}

std::vector<std::string> CaptureManifest::PoseIds() const {
  std::vector<std::string> ids;
  for (const ManifestImage& c : captures) {
    if (std::find(ids.begin(), ids.end(), c.pose) == ids.end()) ids.push_back(c.pose);
  }
  return ids;
}

CaptureManifest LoadManifest(const std::string& path) {
  const Json j = json::ParseFile(path);
  if (!j.is_object()) throw InputError(path + ": a manifest must be a JSON object");
  const json::Object top(j, path, {"target", "captures", "flats", "poses"});
  const fs::path base = fs::path(path).parent_path();
  CaptureManifest m;
  m.path = path;
  if (!j.contains("target"))
    throw InputError(path + ": missing 'target' (a spec file or an inline spec)");
  if (j.at("target").is_string()) {
    m.target = target::LoadTargetSpec((base / j.at("target").get<std::string>()).string());
  } else {
    m.target = target::ParseTargetSpec(j.at("target").dump(), path + ": target");
  }
  int with_level = 0, flat_levels = 0, with_pose = 0, flat_poses = 0, with_camera = 0,
      flat_cameras = 0;
  m.captures = ReadList(j, "captures", path, base, &with_level, &with_pose, &with_camera);
  m.flats = ReadList(j, "flats", path, base, &flat_levels, &flat_poses, &flat_cameras);
  if (m.captures.empty()) throw InputError(path + ": 'captures' must list at least one image");
  if (with_level != 0 && with_level != static_cast<int>(m.captures.size())) {
    throw InputError(path +
                     ": some captures have a level and some do not; give every capture its "
                     "level, or none for a single-level set");
  }
  m.levels_given = with_level != 0;
  if (j.contains("poses")) {
    const Json& poses = j.at("poses");
    if (!poses.is_string() || (poses != "single" && poses != "multi")) {
      throw InputError(
          path +
          ": 'poses' must be \"single\" (every capture one pose, the default) or \"multi\" "
          "(one board pose per capture)");
    }
    if (poses == "single" && with_pose > 0) {
      throw InputError(
          path +
          ": \"poses\": \"single\" says every capture shares one pose, but the captures have "
          "\"pose\" ids; remove one or the other");
    }
    if (poses == "multi") {
      if (with_pose > 0) {
        throw InputError(
            path +
            ": \"poses\": \"multi\" gives every capture a pose of its own; remove it, or the "
            "captures' \"pose\" ids");
      }
      // A rig's cameras see one moment in images of one file name (cam0/0001.png and
      // cam1/0001.png): the moment is the name without its folder and extension.
      for (ManifestImage& c : m.captures)
        c.pose = with_camera > 0 ? fs::path(c.name).stem().string() : c.name;
    }
  }
  if (with_camera != 0 && with_camera != static_cast<int>(m.captures.size())) {
    throw InputError(path +
                     ": some captures have a \"camera\" and some do not; in a rig every capture "
                     "names its camera");
  }
  if (with_camera == 0 && flat_cameras > 0)
    throw InputError(path + ": a flat names a \"camera\" but no capture does; remove it");
  if (with_camera > 0) {
    if (with_pose == 0 && !(j.contains("poses") && j.at("poses") == "multi")) {
      throw InputError(path +
                       ": a rig's captures need their moments: a \"pose\" id per capture (one "
                       "id for the images the cameras took together), or \"poses\": \"multi\" "
                       "(the moment is the image's file name without folder and extension)");
    }
    std::set<std::tuple<std::string, std::string, double>> seen;  // camera, moment, level
    for (const ManifestImage& c : m.captures) {
      if (!seen.insert({c.camera, c.pose, c.level}).second) {
        throw InputError(path + ": camera " + c.camera + " has two captures of moment '" + c.pose +
                         "' at level " + std::to_string(c.level) + " (the second " + c.name +
                         "); give each its own moment");
      }
    }
  }
  if (with_pose != 0 && with_pose != static_cast<int>(m.captures.size())) {
    throw InputError(
        path +
        ": some captures have a \"pose\" and some do not; give every capture its pose id, or none "
        "for a single-pose set");
  }
  m.multi_pose = m.PoseIds().size() > 1;
  if (flat_levels != static_cast<int>(m.flats.size())) {
    throw InputError(path + ": every flat needs its level (0 for a dark frame)");
  }
  return m;
}

}  // namespace orthocal::detect
