#include "orthocal/detect/corner_files.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <filesystem>
#include <map>
#include <set>
#include <tuple>

#include <nlohmann/json.hpp>

#include "orthocal/core/error.h"
#include "orthocal/io/atomic_file.h"
#include "orthocal/io/csv.h"
#include "orthocal/io/image_io.h"
#include "orthocal/json/json_input.h"

namespace orthocal::detect {
namespace {

using Json = nlohmann::json;
namespace fs = std::filesystem;

std::string Extension(const std::string& path) {
  std::string e = fs::path(path).extension().string();
  std::transform(e.begin(), e.end(), e.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return e;
}

// Every capture's size and bit depth: the first image of its camera that the file names and
// that can be read (relative to the file's folder), the size given in the options over it.
void SetImageSizes(const std::string& path, const CornerFileOptions& options,
                   ManifestDetection* d) {
  const fs::path base = fs::path(path).parent_path();
  std::set<std::string> cameras;
  for (const CaptureDetection& c : d->captures) cameras.insert(c.camera);
  for (const std::string& camera : cameras) {
    int width = options.width.value_or(0), height = options.height.value_or(0), bits = 8;
    for (const CaptureDetection& c : d->captures) {
      if (c.camera != camera) continue;
      const fs::path p = fs::path(c.image).is_absolute() ? fs::path(c.image) : base / c.image;
      std::error_code ec;
      if (!fs::is_regular_file(p, ec)) continue;
      cv::Mat image;
      try {
        image = io::ReadImage(p.string());
      } catch (const InputError&) {
        continue;  // not an image orthocal reads: the next one, or --image-size
      }
      bits = image.depth() == CV_16U ? 16 : 8;
      if (!options.width || !options.height) width = image.cols, height = image.rows;
      break;
    }
    if (width < 1 || height < 1) {
      throw InputError(path + ": the image size" + (camera.empty() ? "" : " of camera " + camera) +
                       " is unknown (the images it names are not beside it); give it with "
                       "--image-size WxH");
    }
    for (CaptureDetection& c : d->captures) {
      if (c.camera == camera) c.width = width, c.height = height, c.bit_depth = bits;
    }
  }
}

void Finish(ManifestDetection* d) {
  // A rig: every capture names its camera, and a camera has one capture per moment and level.
  if (IsRig(*d)) {
    std::set<std::tuple<std::string, std::string, double>> seen;  // camera, moment, level
    for (const CaptureDetection& c : d->captures) {
      if (c.camera.empty()) {
        throw InputError(d->manifest + ": image " + c.image +
                         " names no camera, and others do; in a rig every capture names its "
                         "camera");
      }
      if (!seen.insert({c.camera, c.pose, c.level}).second) {
        throw InputError(d->manifest + ": camera " + c.camera + " has two images of moment '" +
                         c.pose + "' (the second " + c.image +
                         "); give each image its own moment (a pose column)");
      }
    }
  }
  std::vector<std::string> poses;
  for (const CaptureDetection& c : d->captures) {
    if (std::find(poses.begin(), poses.end(), c.pose) == poses.end()) poses.push_back(c.pose);
  }
  d->multi_pose = poses.size() > 1;
  for (CaptureDetection& c : d->captures) {
    std::vector<int> ids;
    for (const DetectedCorner& k : c.detection.corners) ids.push_back(k.tag_id);
    std::sort(ids.begin(), ids.end());
    ids.erase(std::unique(ids.begin(), ids.end()), ids.end());
    c.detection.tag_ids = ids;
    c.detection.tags_detected = static_cast<int>(ids.size());
    if (c.intensity_source.empty()) c.intensity_source = "none";
  }
}

target::TargetSpec PointsTarget(const CornerFileOptions& options) {
  if (options.target) return *options.target;
  target::TargetSpec t;
  t.type = "points";
  t.rows = t.cols = 0;
  t.units = "board units";
  return t;
}

ManifestDetection ReadDetectionsJson(const std::string& path) {
  const Json j = json::ParseFile(path);
  ManifestDetection d;
  d.manifest = path;
  try {
    if (!j.contains("target"))
      throw InputError(path +
                       ": 'target' is missing; is this a file written by orthocal detect -o?");
    d.target = target::ParseTargetSpec(j.at("target").dump(), path + ": target");
    if (!j.contains("images") || !j.at("images").is_array())
      throw InputError(path + ": 'images' must be a list");
    int index = 0;
    for (const Json& im : j.at("images")) {
      const std::string where = path + ": images[" + std::to_string(index++) + "]";
      CaptureDetection c;
      c.image = im.at("image").get<std::string>();
      c.pose = im.value("pose", std::string());
      c.camera = im.value("camera", std::string());
      c.level = im.value("level", 1.0);
      c.width = im.at("width").get<int>();
      c.height = im.at("height").get<int>();
      c.bit_depth = im.value("bit_depth", 8);
      c.intensity_source = im.value("intensity_source", std::string("none"));
      c.flat = im.value("flat", std::string());
      if (im.contains("white_level")) {
        c.white_level = im.at("white_level").get<double>();
        if (!std::isfinite(*c.white_level) || *c.white_level < 0)
          throw InputError(where + ".white_level must be a finite number >= 0");
      }
      if (!std::isfinite(c.level) || c.level < 0)
        throw InputError(where + ".level must be a finite number >= 0");
      if (c.width < 1 || c.height < 1)
        throw InputError(where + ": width and height must be positive");
      std::set<std::pair<int, int>> seen;  // (tag, corner)
      for (const Json& k : im.at("corners")) {
        DetectedCorner corner;
        corner.tag_id = k.at("tag_id").get<int>();
        corner.corner = k.at("corner").get<int>();
        corner.board_x = k.at("board_x").get<double>();
        corner.board_y = k.at("board_y").get<double>();
        corner.board_z = k.value("board_z", 0.0);
        corner.pixel_x = k.at("pixel_x").get<double>();
        corner.pixel_y = k.at("pixel_y").get<double>();
        corner.refined = k.value("refined", true);
        if (k.contains("intensity") && k.at("intensity").is_number())
          corner.intensity = k.at("intensity").get<double>();
        for (double v :
             {corner.board_x, corner.board_y, corner.board_z, corner.pixel_x, corner.pixel_y}) {
          if (!std::isfinite(v)) throw InputError(where + ": a corner has a non-finite coordinate");
        }
        if (!seen.insert({corner.tag_id, corner.corner}).second) {
          throw InputError(where + ": corner " + std::to_string(corner.corner) + " of tag " +
                           std::to_string(corner.tag_id) +
                           " is given twice; a view has each corner once");
        }
        c.detection.corners.push_back(corner);
      }
      d.captures.push_back(c);
    }
  } catch (const Json::exception& e) {
    throw InputError(path + ": a field is missing or has the wrong type (" + std::string(e.what()) +
                     ")");
  }
  if (d.captures.empty()) throw InputError(path + ": no images");
  Finish(&d);
  return d;
}

// A corners CSV's columns: every one is read, and one the reader does not know is refused
// rather than ignored (a `camera` column ignored once merged a rig's cameras into one).
void CheckCsvColumns(const std::string& path, const io::TextTable& t) {
  static const std::vector<std::string> kKnown = {"image",   "board_x", "board_y", "board_z",
                                                  "pixel_x", "pixel_y", "level",   "pose",
                                                  "tag_id",  "corner",  "camera"};
  for (const std::string& name : t.header) {
    if (std::find(kKnown.begin(), kKnown.end(), name) != kKnown.end()) continue;
    const std::string near = json::Nearest(name, kKnown);
    throw InputError(path + ": unknown column '" + name + "'" +
                     (near.empty() ? "" : " (did you mean '" + near + "'?)") +
                     "; a corners CSV has image, board_x, board_y, board_z, pixel_x, pixel_y and "
                     "may have level, pose, tag_id, corner, camera: rename or remove the column");
  }
}

ManifestDetection ReadCornersCsv(const std::string& path, const CornerFileOptions& options) {
  const io::TextTable t = io::ReadTextTable(path, ',');
  CheckCsvColumns(path, t);
  auto column = [&](const char* name, bool required) {
    const int c = t.Column(name);
    if (required && c < 0) {
      throw InputError(path + ": the column '" + std::string(name) +
                       "' is missing; a corners CSV needs image, board_x, board_y, board_z, "
                       "pixel_x, pixel_y (and may have level, "
                       "pose, tag_id, corner)");
    }
    return c;
  };
  const int image = column("image", true), bx = column("board_x", true),
            by = column("board_y", true), bz = column("board_z", true),
            px = column("pixel_x", true), py = column("pixel_y", true);
  const int level = column("level", false), pose = column("pose", false),
            tag = column("tag_id", false), corner = column("corner", false),
            camera = column("camera", false);
  if ((tag < 0) != (corner < 0))
    throw InputError(path + ": give both tag_id and corner columns, or neither");
  // Ids of board points, where the file has none: distinct points in sorted order.
  std::map<std::array<double, 3>, int> point_ids;
  if (tag < 0) {
    for (size_t r = 0; r < t.rows.size(); ++r) {
      point_ids[{io::CellNumber(t, r, bx, path), io::CellNumber(t, r, by, path),
                 io::CellNumber(t, r, bz, path)}] = 0;
    }
    int next = 0;
    for (auto& [p, id] : point_ids) id = next++;
  }
  ManifestDetection d;
  d.manifest = path;
  d.target = PointsTarget(options);
  std::map<std::pair<std::string, std::string>, size_t> capture_of;  // (camera, image)
  std::set<std::tuple<size_t, int, int>> seen;                       // (capture, tag, corner)
  for (size_t r = 0; r < t.rows.size(); ++r) {
    const std::string& name = t.rows[r][static_cast<size_t>(image)];
    const std::string line = path + ":" + std::to_string(t.lines[r]);
    if (name.empty()) throw InputError(line + ": the image name is empty");
    const std::string cam = camera >= 0 ? t.rows[r][static_cast<size_t>(camera)] : "";
    if (camera >= 0 && cam.empty())
      throw InputError(line + ": the camera is empty; every row of a rig's file names its camera");
    auto it = capture_of.find({cam, name});
    const double l = level >= 0 ? io::CellNumber(t, r, level, path) : 1.0;
    if (l < 0) throw InputError(line + ": level must be >= 0");
    // A rig's moment without a pose column: the image's name without folder and extension, so
    // that cam0/0001.png and cam1/0001.png (or a timestamp in both) are one moment.
    const std::string p = pose >= 0     ? t.rows[r][static_cast<size_t>(pose)]
                          : camera >= 0 ? fs::path(name).stem().string()
                                        : name;
    if (it == capture_of.end()) {
      CaptureDetection c;
      c.image = name;
      c.level = l;
      c.pose = p;
      c.camera = cam;
      it = capture_of.emplace(std::make_pair(cam, name), d.captures.size()).first;
      d.captures.push_back(c);
    }
    CaptureDetection& c = d.captures[it->second];
    if (c.level != l || c.pose != p) {
      throw InputError(path + ":" + std::to_string(t.lines[r]) + ": image " + name +
                       " has rows with different levels or poses; one image is one capture");
    }
    DetectedCorner k;
    k.board_x = io::CellNumber(t, r, bx, path);
    k.board_y = io::CellNumber(t, r, by, path);
    k.board_z = io::CellNumber(t, r, bz, path);
    k.pixel_x = io::CellNumber(t, r, px, path);
    k.pixel_y = io::CellNumber(t, r, py, path);
    if (tag >= 0) {
      k.tag_id = static_cast<int>(io::CellNumber(t, r, tag, path));
      k.corner = static_cast<int>(io::CellNumber(t, r, corner, path));
    } else {
      k.tag_id = point_ids.at({k.board_x, k.board_y, k.board_z});
      k.corner = 0;
    }
    k.refined = true;
    if (!seen.insert({it->second, k.tag_id, k.corner}).second) {
      throw InputError(path + ":" + std::to_string(t.lines[r]) + ": image " + name +
                       " gives the corner at board (" + t.rows[r][static_cast<size_t>(bx)] + ", " +
                       t.rows[r][static_cast<size_t>(by)] +
                       ") a second time; a view has each corner once (two cameras' corners in "
                       "one file? name each row's camera in a 'camera' column)");
    }
    c.detection.corners.push_back(k);
  }
  if (d.captures.empty()) throw InputError(path + ": no corners");
  SetImageSizes(path, options, &d);
  Finish(&d);
  return d;
}

ManifestDetection ReadMrcalVnl(const std::string& path, const CornerFileOptions& options) {
  if (!options.target || !options.target->is_chessboard()) {
    throw InputError(
        path +
        ": mrcal's corners.vnl lists chessboard corners without their board points; give the "
        "chessboard "
        "with --target (a spec {\"type\": \"chessboard\", \"cols\", \"rows\", \"square\"})");
  }
  const target::TargetSpec& spec = *options.target;
  const io::TextTable t = io::ReadTextTable(path, ' ');
  const int file = t.Column("filename"), x = t.Column("x"), y = t.Column("y"),
            level = t.Column("level");
  if (file < 0 || x < 0 || y < 0)
    throw InputError(path + ": a corners.vnl needs the columns filename, x, y (and level)");
  ManifestDetection d;
  d.manifest = path;
  d.target = spec;
  std::map<std::string, size_t> capture_of;
  std::vector<int> rows_of;  // rows seen per capture
  for (size_t r = 0; r < t.rows.size(); ++r) {
    const std::string& name = t.rows[r][static_cast<size_t>(file)];
    auto it = capture_of.find(name);
    if (it == capture_of.end()) {
      CaptureDetection c;
      c.image = name;
      c.pose = name;
      it = capture_of.emplace(name, d.captures.size()).first;
      d.captures.push_back(c);
      rows_of.push_back(0);
    }
    const size_t ci = it->second;
    const std::string& xs = t.rows[r][static_cast<size_t>(x)];
    if (xs == "-") continue;  // no board in this image
    const int k = rows_of[ci]++;
    if (k >= spec.tag_count()) {
      throw InputError(path + ":" + std::to_string(t.lines[r]) + ": image " + name +
                       " has more than the " + std::to_string(spec.tag_count()) + " corners of a " +
                       std::to_string(spec.cols) + " x " + std::to_string(spec.rows) +
                       " chessboard; check --target");
    }
    if (level >= 0 && t.rows[r][static_cast<size_t>(level)] == "-")
      continue;  // a corner mrgingham did not find
    DetectedCorner c;
    c.tag_id = k;
    c.corner = 0;
    c.board_x = (k % spec.cols) * spec.square;
    c.board_y = (k / spec.cols) * spec.square;
    c.pixel_x = io::CellNumber(t, r, x, path);
    c.pixel_y = io::CellNumber(t, r, y, path);
    c.refined = true;
    d.captures[ci].detection.corners.push_back(c);
  }
  for (size_t ci = 0; ci < d.captures.size(); ++ci) {
    if (rows_of[ci] != 0 && rows_of[ci] != spec.tag_count()) {
      throw InputError(path + ": image " + d.captures[ci].image + " has " +
                       std::to_string(rows_of[ci]) + " corner rows, a " +
                       std::to_string(spec.cols) + " x " + std::to_string(spec.rows) +
                       " chessboard has " + std::to_string(spec.tag_count()) + "; check --target");
    }
  }
  if (d.captures.empty()) throw InputError(path + ": no images");
  SetImageSizes(path, options, &d);
  Finish(&d);
  return d;
}

}  // namespace

CornerFileKind CornerFileKindOf(const std::string& path) {
  const std::string e = Extension(path);
  if (e == ".csv") return CornerFileKind::kCornersCsv;
  if (e == ".vnl") return CornerFileKind::kMrcalVnl;
  if (e == ".json") {
    try {
      const Json j = Json::parse(io::ReadFile(path));
      if (j.is_object() && j.contains("format") && j["format"] == "orthocal-detections")
        return CornerFileKind::kDetectionsJson;
    } catch (const Json::exception&) {
    }
  }
  return CornerFileKind::kNone;
}

ManifestDetection LoadCornerFile(const std::string& path, const CornerFileOptions& options) {
  if ((options.width && *options.width < 1) || (options.height && *options.height < 1)) {
    throw InputError("the image size must be positive");
  }
  switch (CornerFileKindOf(path)) {
    case CornerFileKind::kDetectionsJson:
      return ReadDetectionsJson(path);
    case CornerFileKind::kCornersCsv:
      return ReadCornersCsv(path, options);
    case CornerFileKind::kMrcalVnl:
      return ReadMrcalVnl(path, options);
    case CornerFileKind::kNone:
      break;
  }
  throw InputError(
      path + ": not a corner file (orthocal detections .json, corners .csv or mrcal corners .vnl)");
}

}  // namespace orthocal::detect
