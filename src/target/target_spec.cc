#include "orthocal/target/target_spec.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <sstream>

#include <nlohmann/json.hpp>

#include "orthocal/core/error.h"
#include "orthocal/core/text_file.h"
#include "orthocal/io/atomic_file.h"
#include "orthocal/json/json_input.h"
#include "orthocal/target/aruco_dictionary.h"
#include "orthocal/target/tag_family.h"

namespace orthocal::target {
namespace {

using Json = nlohmann::json;

std::string Trim(const std::string& s) {
  const size_t b = s.find_first_not_of(" \t\r\n");
  if (b == std::string::npos) return "";
  const size_t e = s.find_last_not_of(" \t\r\n");
  return s.substr(b, e - b + 1);
}

// Kalibr's target yaml is flat `key: value` lines; that is all this reads.
std::map<std::string, std::string> ParseFlatYaml(const std::string& text,
                                                 const std::string& source) {
  std::map<std::string, std::string> out;
  std::istringstream in(text);
  std::string line;
  int number = 0;
  while (std::getline(in, line)) {
    ++number;
    const size_t hash = line.find('#');
    if (hash != std::string::npos) line = line.substr(0, hash);
    line = Trim(line);
    if (line.empty() || line == "---") continue;
    const size_t colon = line.find(':');
    if (colon == std::string::npos) {
      throw InputError(source + ": line " + std::to_string(number) +
                       " is not 'key: value'; Kalibr target files are flat key: value lines");
    }
    std::string value = Trim(line.substr(colon + 1));
    if (value.size() >= 2 && (value.front() == '\'' || value.front() == '"') &&
        value.back() == value.front()) {
      value = value.substr(1, value.size() - 2);
    }
    const std::string key = Trim(line.substr(0, colon));
    if (!out.emplace(key, value).second) {
      throw InputError(source + ": line " + std::to_string(number) + ": '" + key +
                       "' is given twice; keep one");
    }
  }
  return out;
}

double YamlNumber(const std::map<std::string, std::string>& y, const std::string& key,
                  const std::string& source) {
  const auto it = y.find(key);
  if (it == y.end()) throw InputError(source + ": missing '" + key + "'");
  const std::optional<double> v = ParseDecimal(it->second);
  if (!v)
    throw InputError(source + ": '" + key + "' must be a finite decimal number, got '" +
                     it->second + "'");
  return *v;
}

// An integer field of the yaml: digits only, 1..limit.
int YamlInteger(const std::map<std::string, std::string>& y, const std::string& key,
                const std::string& source, int limit) {
  const double v = YamlNumber(y, key, source);
  if (v != std::floor(v) || v < 0 || v > limit) {
    throw InputError(source + ": '" + key + "' must be a whole number from 0 to " +
                     std::to_string(limit) + ", got '" + y.at(key) + "'");
  }
  return static_cast<int>(v);
}

TargetSpec FromKalibrYaml(const std::string& text, const std::string& source) {
  const auto y = ParseFlatYaml(text, source);
  const auto type = y.find("target_type");
  if (type == y.end()) throw InputError(source + ": missing 'target_type'");
  if (type->second != "aprilgrid") {
    throw InputError(source + ": target_type '" + type->second +
                     "' is not supported; orthocal reads Kalibr 'aprilgrid' targets");
  }
  const std::vector<std::string> known = {"target_type", "tagCols",    "tagRows",  "tagSize",
                                          "tagSpacing",  "codeOffset", "tag_cols", "tag_rows",
                                          "tag_size",    "tag_spacing"};
  for (const auto& [key, value] : y) {
    if (std::find(known.begin(), known.end(), key) != known.end()) continue;
    const std::string near = json::Nearest(key, known);
    throw InputError(
        source + ": unknown key '" + key + "'" +
        (near.empty() ? "" : "; did you mean '" + near + "'?") +
        " (a Kalibr aprilgrid has target_type, tagCols, tagRows, tagSize, tagSpacing, codeOffset)");
  }
  auto name = [&](const char* a, const char* b) -> std::string {
    if (y.count(a) && y.count(b))
      throw InputError(source + ": both '" + a + "' and '" + b + "' are given; keep one");
    if (!y.count(a) && !y.count(b)) throw InputError(source + ": missing '" + a + "'");
    return y.count(a) ? a : b;
  };
  auto pick = [&](const char* a, const char* b) { return YamlNumber(y, name(a, b), source); };
  TargetSpec spec;
  spec.rows = YamlInteger(y, name("tagRows", "tag_rows"), source, kMaxTargetSide);
  spec.cols = YamlInteger(y, name("tagCols", "tag_cols"), source, kMaxTargetSide);
  if (y.count("codeOffset")) spec.first_id = YamlInteger(y, "codeOffset", source, 1 << 20);
  spec.tag_size = pick("tagSize", "tag_size");
  spec.tag_spacing = pick("tagSpacing", "tag_spacing");
  spec.family = "tag36h11";
  spec.border_bits = 2;
  spec.corner_squares = true;
  spec.units = "m";
  return spec;
}

// The fields a chessboard and a ChArUco board share: the square, units and detector; no tags.
TargetSpec CheckeredSpec(const json::Object& o, const std::string& type) {
  TargetSpec spec;
  spec.type = type;
  spec.square = o.Number("square", 0.0);
  spec.units = o.String("units", spec.units);
  spec.detector = o.String("detector", "orthocal");
  spec.family.clear();
  spec.border_bits = 0;
  spec.corner_squares = false;
  return spec;
}

// {"type": "chessboard", "cols": 9, "rows": 6, "square": 0.025, "units": "m"}: cols × rows inner
// corners.
TargetSpec ChessboardFromJson(const Json& j, const std::string& source) {
  const json::Object o(j, source, {"type", "rows", "cols", "square", "units", "detector"});
  const std::string hint = "chessboard: cols x rows inner corners, square side";
  for (const char* required : {"rows", "cols", "square"}) o.Require(required, hint);
  TargetSpec spec = CheckeredSpec(o, "chessboard");
  spec.rows = o.Integer("rows", 0, 2, kMaxTargetSide);
  spec.cols = o.Integer("cols", 0, 2, kMaxTargetSide);
  return spec;
}

// {"type": "charuco", "squares_x": 5, "squares_y": 7, "square": 0.04, "marker": 0.02,
//  "dictionary": "DICT_4X4_50"}: stored as (squares_x − 1) × (squares_y − 1) inner corners.
TargetSpec CharucoFromJson(const Json& j, const std::string& source) {
  const json::Object o(
      j, source,
      {"type", "squares_x", "squares_y", "square", "marker", "dictionary", "units", "detector"});
  const std::string hint =
      "charuco: squares_x, squares_y (squares, as cv::aruco::CharucoBoard), square and marker "
      "sides, dictionary";
  for (const char* required : {"squares_x", "squares_y", "square", "marker", "dictionary"})
    o.Require(required, hint);
  TargetSpec spec = CheckeredSpec(o, "charuco");
  spec.cols = o.Integer("squares_x", 0, 2, kMaxTargetSide + 1) - 1;
  spec.rows = o.Integer("squares_y", 0, 2, kMaxTargetSide + 1) - 1;
  spec.marker = o.Number("marker", 0.0);
  spec.dictionary = o.String("dictionary", "");
  return spec;
}

TargetSpec FromJson(const Json& j, const std::string& source) {
  if (!j.is_object()) throw InputError(source + ": a target spec must be a JSON object");
  if (j.contains("type") && j.at("type") == "chessboard") return ChessboardFromJson(j, source);
  if (j.contains("type") && j.at("type") == "charuco") return CharucoFromJson(j, source);
  const json::Object o(j, source,
                       {"type", "family", "rows", "cols", "tag_size", "tag_spacing", "border_bits",
                        "corner_squares", "first_id", "units"});
  for (const char* required : {"rows", "cols", "tag_size", "tag_spacing"}) o.Require(required);
  TargetSpec spec;
  spec.type = o.String("type", spec.type);
  spec.family = o.String("family", spec.family);
  spec.rows = o.Integer("rows", spec.rows, 1, kMaxTargetSide);
  spec.cols = o.Integer("cols", spec.cols, 1, kMaxTargetSide);
  spec.tag_size = o.Number("tag_size", spec.tag_size);
  spec.tag_spacing = o.Number("tag_spacing", spec.tag_spacing);
  spec.border_bits = o.Integer("border_bits", spec.border_bits);
  spec.corner_squares = o.Boolean("corner_squares", spec.border_bits == 2);
  spec.first_id = o.Integer("first_id", spec.first_id);
  spec.units = o.String("units", spec.units);
  return spec;
}

}  // namespace

TargetSpec ParseTargetSpec(const std::string& text, const std::string& source) {
  const std::string trimmed = Trim(text);
  TargetSpec spec;
  if (!trimmed.empty() && trimmed.front() == '{') {
    spec = FromJson(json::Parse(trimmed, source), source);
  } else if (trimmed.find("target_type") != std::string::npos) {
    spec = FromKalibrYaml(trimmed, source);
  } else {
    throw InputError(source + ": neither a JSON target spec nor a Kalibr aprilgrid yaml");
  }
  Validate(spec, source);
  return spec;
}

TargetSpec LoadTargetSpec(const std::string& path) {
  return ParseTargetSpec(io::ReadFile(path), path);
}

namespace {

void ValidateUnits(const TargetSpec& spec, const std::string& source) {
  static const char* kUnits[] = {"m", "cm", "mm", "in", "px", "unit"};
  bool known_unit = false;
  for (const char* u : kUnits) known_unit = known_unit || spec.units == u;
  if (!known_unit) {
    throw InputError(source + ": units '" + spec.units +
                     "' unknown; use m, cm, mm, in, px or unit");
  }
}

void ValidateCharuco(const TargetSpec& spec, const std::string& source) {
  if (spec.rows < 1 || spec.cols < 1 || spec.rows > kMaxTargetSide || spec.cols > kMaxTargetSide) {
    throw InputError(source + ": a ChArUco board needs 2.." + std::to_string(kMaxTargetSide + 1) +
                     " squares each way (squares_x, squares_y), got " +
                     std::to_string(spec.cols + 1) + " x " + std::to_string(spec.rows + 1));
  }
  if (!(std::isfinite(spec.square) && spec.square > 0)) {
    throw InputError(source + ": square must be a positive length (the side of one square), got " +
                     std::to_string(spec.square));
  }
  if (!(std::isfinite(spec.marker) && spec.marker > 0 && spec.marker < spec.square)) {
    throw InputError(source + ": marker must be a positive length below square (" +
                     std::to_string(spec.square) + "), got " + std::to_string(spec.marker));
  }
  ArucoDictionaryInfo dictionary;
  try {
    dictionary = GetArucoDictionary(spec.dictionary);
  } catch (const InputError& e) {
    throw InputError(source + ": dictionary: " + e.what());
  }
  const long markers = static_cast<long>(spec.cols + 1) * (spec.rows + 1) / 2;
  if (markers > dictionary.markers) {
    throw InputError(source + ": a " + std::to_string(spec.cols + 1) + " x " +
                     std::to_string(spec.rows + 1) + " board needs " + std::to_string(markers) +
                     " markers but " + spec.dictionary + " has " +
                     std::to_string(dictionary.markers) +
                     "; use a larger dictionary (DICT_4X4_1000, ...) or fewer squares");
  }
  if (spec.detector != "orthocal" && spec.detector != "opencv") {
    throw InputError(source + ": detector '" + spec.detector +
                     "' unknown for a ChArUco board; use \"orthocal\" (the default) or "
                     "\"opencv\" (interpolateCornersCharuco)");
  }
  ValidateUnits(spec, source);
}

}  // namespace

void Validate(const TargetSpec& spec, const std::string& source) {
  if (spec.type == "charuco") {
    ValidateCharuco(spec, source);
    return;
  }
  if (spec.type == "chessboard") {
    if (spec.rows < 2 || spec.cols < 2 || spec.rows > kMaxTargetSide ||
        spec.cols > kMaxTargetSide) {
      throw InputError(source + ": a chessboard needs 2.." + std::to_string(kMaxTargetSide) +
                       " inner corners each way (cols, rows), got " + std::to_string(spec.cols) +
                       " x " + std::to_string(spec.rows));
    }
    if (!(std::isfinite(spec.square) && spec.square > 0)) {
      throw InputError(source +
                       ": square must be a positive length (the side of one square), got " +
                       std::to_string(spec.square));
    }
    if (spec.detector != "orthocal" && spec.detector != "sb" && spec.detector != "classic") {
      throw InputError(source + ": detector '" + spec.detector +
                       "' unknown; use \"orthocal\" (the default), \"sb\" "
                       "(findChessboardCornersSB) or \"classic\" (findChessboardCorners + "
                       "cornerSubPix, as OpenCV's sample calibration)");
    }
    ValidateUnits(spec, source);
    return;
  }
  if (spec.type != "aprilgrid") {
    throw InputError(source + ": type '" + spec.type +
                     "' is not supported; use \"aprilgrid\", \"chessboard\" or \"charuco\"");
  }
  TagFamilyInfo family;
  try {
    family = GetTagFamily(spec.family);
  } catch (const InputError& e) {
    throw InputError(source + ": family: " + e.what());
  }
  if (spec.rows < 1 || spec.cols < 1 || spec.rows > kMaxTargetSide || spec.cols > kMaxTargetSide) {
    throw InputError(source + ": rows and cols must be 1.." + std::to_string(kMaxTargetSide) +
                     ", got " + std::to_string(spec.rows) + " x " + std::to_string(spec.cols));
  }
  if (!(std::isfinite(spec.tag_size) && spec.tag_size > 0)) {
    throw InputError(source + ": tag_size must be a positive length, got " +
                     std::to_string(spec.tag_size));
  }
  if (!(std::isfinite(spec.tag_spacing) && spec.tag_spacing > 0)) {
    throw InputError(source +
                     ": tag_spacing must be > 0 (the gap divided by tag_size, e.g. 0.3), got " +
                     std::to_string(spec.tag_spacing));
  }
  if (spec.border_bits != 1 && spec.border_bits != 2) {
    throw InputError(source + ": border_bits must be 1 (AprilRobotics) or 2 (Kalibr), got " +
                     std::to_string(spec.border_bits));
  }
  if (spec.border_bits == 2 && !family.classic()) {
    throw InputError(source +
                     ": border_bits 2 needs a classic family (tag36h11, tag36h10, tag25h9, "
                     "tag16h5); " +
                     spec.family + " has data outside its border");
  }
  if (!family.classic()) {
    if (spec.corner_squares) {
      throw InputError(source + ": corner_squares need a classic family; " + spec.family +
                       " draws bits where the squares would be");
    }
    const double outside = (family.total_width - family.width_at_border) / 2.0;
    const double needed = 2.0 * outside / family.width_at_border;
    if (spec.tag_spacing < needed) {
      throw InputError(source + ": tag_spacing " + std::to_string(spec.tag_spacing) +
                       " is too small for " + spec.family +
                       ", whose bits reach outside the border; use at least " +
                       std::to_string(needed));
    }
  }
  if (spec.first_id < 0) {
    throw InputError(source + ": first_id must be >= 0, got " + std::to_string(spec.first_id));
  }
  const long last = static_cast<long>(spec.first_id) + static_cast<long>(spec.rows) * spec.cols - 1;
  if (last >= family.codes) {
    throw InputError(source + ": ids " + std::to_string(spec.first_id) + ".." +
                     std::to_string(last) + " go beyond " + spec.family + "'s " +
                     std::to_string(family.codes) +
                     " tags; use fewer rows or cols, or a lower first_id");
  }
  ValidateUnits(spec, source);
}

std::string ToJson(const TargetSpec& spec) {
  if (spec.is_points()) {
    const nlohmann::ordered_json j = {{"type", spec.type}, {"units", spec.units}};
    return j.dump(2);
  }
  if (spec.type == "chessboard") {
    const nlohmann::ordered_json j = {{"type", spec.type},   {"cols", spec.cols},
                                      {"rows", spec.rows},   {"square", spec.square},
                                      {"units", spec.units}, {"detector", spec.detector}};
    return j.dump(2);
  }
  if (spec.type == "charuco") {
    const nlohmann::ordered_json j = {{"type", spec.type},          {"squares_x", spec.cols + 1},
                                      {"squares_y", spec.rows + 1}, {"square", spec.square},
                                      {"marker", spec.marker},      {"dictionary", spec.dictionary},
                                      {"units", spec.units},        {"detector", spec.detector}};
    return j.dump(2);
  }
  nlohmann::ordered_json j = {{"type", spec.type},
                              {"family", spec.family},
                              {"rows", spec.rows},
                              {"cols", spec.cols},
                              {"tag_size", spec.tag_size},
                              {"tag_spacing", spec.tag_spacing},
                              {"border_bits", spec.border_bits},
                              {"corner_squares", spec.corner_squares},
                              {"first_id", spec.first_id},
                              {"units", spec.units}};
  return j.dump(2);
}

}  // namespace orthocal::target
