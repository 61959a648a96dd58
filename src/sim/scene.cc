#include "orthocal/sim/scene.h"

#include <cmath>
#include <filesystem>
#include <set>

#include <nlohmann/json.hpp>

#include "orthocal/core/error.h"
#include "orthocal/io/atomic_file.h"
#include "orthocal/json/json_input.h"

namespace orthocal::sim {
namespace {

using Json = nlohmann::json;

using Fields = json::Object;

// The largest simulated image side, as CameraModel checks it.
constexpr int kMaxSimulatedSide = 20000;

void Require(bool ok, const std::string& message) {
  if (!ok) throw InputError(message);
}

// The scene's "camera": the simulated lens and sensor.
CameraModel ParseCamera(const Fields& top) {
  const Fields cam(top.Raw("camera"), top.Name("camera"),
                   {"width", "height", "fx", "fy", "cx", "cy", "model", "k1", "k2", "k3", "k4",
                    "p1", "p2", "max_angle_deg"});
  CameraModel c;
  c.width = cam.Integer("width", c.width, 8, kMaxSimulatedSide);
  c.height = cam.Integer("height", c.height, 8, kMaxSimulatedSide);
  c.fx = cam.Number("fx", c.fx, 1e-3);
  c.fy = cam.Number("fy", c.fx, 1e-3);
  c.cx = cam.Number("cx", (c.width - 1) / 2.0);
  c.cy = cam.Number("cy", (c.height - 1) / 2.0);
  const std::string model = cam.String("model", "pinhole");
  if (model == "pinhole") {
    c.distortion = CameraModel::Distortion::kNone;
  } else if (model == "brown_conrady") {
    c.distortion = CameraModel::Distortion::kBrownConrady;
  } else if (model == "kannala_brandt") {
    c.distortion = CameraModel::Distortion::kKannalaBrandt;
  } else if (model == "stereographic") {
    c.distortion = CameraModel::Distortion::kStereographic;
  } else {
    throw InputError(cam.Name("model") +
                     " must be pinhole, brown_conrady, kannala_brandt or stereographic, got '" +
                     model + "'");
  }
  c.k1 = cam.Number("k1", 0);
  c.k2 = cam.Number("k2", 0);
  c.k3 = cam.Number("k3", 0);
  c.k4 = cam.Number("k4", 0);
  c.p1 = cam.Number("p1", 0);
  c.p2 = cam.Number("p2", 0);
  Require(c.fisheye() || c.k4 == 0,
          cam.Name("k4") +
              " is a fisheye coefficient (kannala_brandt, stereographic); brown_conrady uses k1, "
              "k2, k3, p1, p2");
  Require(!c.fisheye() || (c.p1 == 0 && c.p2 == 0),
          cam.Name("p1") + "/p2 are Brown-Conrady coefficients; the fisheyes use k1..k4");
  if (cam.Has("max_angle_deg")) {
    Require(c.fisheye(), cam.Name("max_angle_deg") +
                             " is for the fisheyes (kannala_brandt, stereographic); a pinhole "
                             "lens takes rays short of 90 degrees");
    const double deg = cam.Number("max_angle_deg", 90);
    Require(deg > 0 && deg <= 120, cam.Name("max_angle_deg") + " must be in (0, 120]");
    c.max_angle = deg * M_PI / 180;
  }
  c.Validate(top.Name("camera"));
  return c;
}

// One view's pose: the board's distance, rotation and offset.
ScenePose ParsePose(const Json& j, const std::string& where) {
  const Fields pose(j, where, {"distance", "rotation_deg", "offset"});
  ScenePose p;
  p.distance = pose.Number("distance", 0.0);
  if (pose.Has("rotation_deg")) {
    const auto r = pose.Numbers("rotation_deg", 3);
    p.rotation_deg = Eigen::Vector3d(r[0], r[1], r[2]);
    for (double a : r)
      Require(std::abs(a) < 80, pose.Name("rotation_deg") + " angles must be within ±80 degrees");
  }
  if (pose.Has("offset")) {
    const auto o = pose.Numbers("offset", 2);
    p.offset = Eigen::Vector2d(o[0], o[1]);
  }
  Require(p.distance >= 0, pose.Name("distance") + " must be > 0 (or 0 for automatic)");
  return p;
}

// The scene's "pose_generator": how many views to draw, and within which limits.
PoseGenerator ParseGenerator(const Fields& top) {
  const Fields g(top.Raw("pose_generator"), top.Name("pose_generator"),
                 {"count", "distance", "max_tilt_deg", "max_roll_deg", "margin_px", "in_view",
                  "seed", "facing"});
  PoseGenerator pg;
  pg.count = g.Integer("count", 0);
  Require(pg.count >= 1 && pg.count <= 1000, g.Name("count") + " must be 1..1000");
  Require(g.Has("distance"),
          g.Name("distance") + " is required: [nearest, farthest] distance of the board centre");
  const auto d = g.Numbers("distance", 2);
  pg.distance_min = d[0];
  pg.distance_max = d[1];
  Require(pg.distance_min > 0 && pg.distance_max >= pg.distance_min,
          g.Name("distance") + " must be [min, max] with 0 < min <= max");
  pg.max_tilt_deg = g.Number("max_tilt_deg", pg.max_tilt_deg);
  Require(pg.max_tilt_deg >= 0 && pg.max_tilt_deg <= 75, g.Name("max_tilt_deg") + " must be 0..75");
  pg.max_roll_deg = g.Number("max_roll_deg", pg.max_roll_deg);
  Require(pg.max_roll_deg >= 0 && pg.max_roll_deg <= 75, g.Name("max_roll_deg") + " must be 0..75");
  pg.margin_px = g.Number("margin_px", pg.margin_px);
  Require(pg.margin_px >= 0, g.Name("margin_px") + " must be >= 0");
  pg.in_view = g.Number("in_view", pg.in_view);
  Require(pg.in_view > 0 && pg.in_view <= 1,
          g.Name("in_view") + " must be in (0, 1]: the fraction of tag corners in view");
  const int seed = g.Integer("seed", 1);
  Require(seed >= 0, g.Name("seed") + " must be >= 0");
  pg.seed = static_cast<std::uint64_t>(seed);
  const std::string facing = g.String("facing", "axis");
  Require(facing == "axis" || facing == "line_of_sight",
          g.Name("facing") + " must be axis or line_of_sight, got '" + facing + "'");
  pg.face_line_of_sight = facing == "line_of_sight";
  return pg;
}

// The scene's photometry: vignetting, bit depth, response and noise.
void ParsePhotometry(const Fields& top, Scene& s) {
  if (top.Has("vignetting")) {
    const Fields v(top.Raw("vignetting"), top.Name("vignetting"), {"v2", "v4", "v6", "center"});
    s.v2 = v.Number("v2", 0);
    s.v4 = v.Number("v4", 0);
    s.v6 = v.Number("v6", 0);
    if (v.Has("center")) {
      const auto cc = v.Numbers("center", 2);
      s.vignetting_center_set = true;
      s.vignetting_center = Eigen::Vector2d(cc[0], cc[1]);
    }
  }

  s.bit_depth = top.Integer("bit_depth", s.bit_depth);
  Require(s.bit_depth == 8 || s.bit_depth == 16, top.Name("bit_depth") + " must be 8 or 16");
  const double full = s.bit_depth == 8 ? 255.0 : 65535.0;
  s.saturation = full;
  if (top.Has("response")) {
    const Fields r(top.Raw("response"), top.Name("response"),
                   {"model", "gamma", "coefficients", "gain", "dark", "saturation"});
    s.response = r.String("model", "gamma");
    s.gamma = r.Number("gamma", 1.0);
    s.gain = r.Number("gain", s.gain);
    s.dark = r.Number("dark", s.dark);
    s.saturation = r.Number("saturation", full);
    if (s.response == "polynomial") {
      Require(r.Has("coefficients"),
              r.Name("coefficients") + " is required for a polynomial response");
      s.polynomial = r.Numbers("coefficients", 0);
      Require(!s.polynomial.empty(), r.Name("coefficients") + " must not be empty");
    } else {
      Require(s.response == "gamma",
              r.Name("model") + " must be gamma or polynomial, got '" + s.response + "'");
      Require(s.gamma > 0, r.Name("gamma") + " must be > 0");
    }
    Require(s.gain > 0, r.Name("gain") + " must be > 0");
    Require(s.dark >= 0 && s.dark < s.saturation, r.Name("dark") + " must be in [0, saturation)");
    Require(
        s.saturation > 0 && s.saturation <= full,
        r.Name("saturation") + " must be in (0, " + std::to_string(static_cast<int>(full)) + "]");
  }
  if (top.Has("noise")) {
    const Fields n(top.Raw("noise"), top.Name("noise"), {"read", "electrons_per_dn", "seed"});
    s.read_noise = n.Number("read", 0);
    s.electrons_per_dn = n.Number("electrons_per_dn", 0);
    s.seed = static_cast<std::uint64_t>(n.Integer("seed", 1, 0));
    Require(s.read_noise >= 0, n.Name("read") + " must be >= 0");
    Require(s.electrons_per_dn >= 0,
            n.Name("electrons_per_dn") + " must be >= 0 (0: no shot noise)");
  }
}

}  // namespace

Scene ParseScene(const std::string& text, const std::string& source, const std::string& base_dir) {
  const Json j = json::Parse(text, source);
  const Fields top(j, source, {"type",       "target",          "camera",
                               "pose",       "poses",           "pose_generator",
                               "levels",     "repeats",         "black_reflectance",
                               "vignetting", "response",        "noise",
                               "blur_sigma", "bit_depth",       "flats",
                               "dark_frame", "shift_per_level", "supersample",
                               "seed",       "sigma",           "cycles"});
  Scene s;
  s.type = top.String("type", "camera");
  if (s.type == "paper_sensor") {
    s.paper_sigma = top.Number("sigma", s.paper_sigma);
    s.paper_cycles = top.Integer("cycles", s.paper_cycles);
    s.seed = static_cast<std::uint64_t>(top.Integer("seed", 1, 0));
    Require(s.paper_sigma >= 0, top.Name("sigma") + " must be >= 0");
    Require(s.paper_cycles >= 1 && s.paper_cycles <= 1000, top.Name("cycles") + " must be 1..1000");
    return s;
  }
  Require(s.type == "camera",
          top.Name("type") + " must be \"camera\" or \"paper_sensor\", got '" + s.type + "'");

  Require(top.Has("target"), source + ": missing 'target' (a spec object or a file name)");
  if (top.Raw("target").is_string()) {
    const std::filesystem::path p =
        std::filesystem::path(base_dir) / top.Raw("target").get<std::string>();
    s.target = target::LoadTargetSpec(p.string());
  } else {
    s.target = target::ParseTargetSpec(top.Raw("target").dump(), top.Name("target"));
  }

  Require(top.Has("camera"), source + ": missing 'camera'");
  s.camera = ParseCamera(top);

  Require(static_cast<int>(top.Has("pose")) + static_cast<int>(top.Has("poses")) +
                  static_cast<int>(top.Has("pose_generator")) <=
              1,
          source + ": give one of 'pose' (one view), 'poses' (a list) or 'pose_generator'");
  if (top.Has("pose")) {
    const ScenePose p = ParsePose(top.Raw("pose"), top.Name("pose"));
    s.distance = p.distance;
    s.rotation_deg = p.rotation_deg;
    s.offset = p.offset;
  }
  if (top.Has("poses")) {
    const Json& list = top.Raw("poses");
    Require(list.is_array() && !list.empty() && list.size() <= 1000,
            top.Name("poses") + " must be a list of 1 to 1000 poses");
    for (size_t i = 0; i < list.size(); ++i)
      s.views.push_back(ParsePose(list[i], top.Name("poses") + "[" + std::to_string(i) + "]"));
  }
  if (top.Has("pose_generator")) s.generator = ParseGenerator(top);

  if (top.Has("levels")) s.levels = top.Numbers("levels", 0);
  Require(!s.levels.empty(), top.Name("levels") + " must list at least one level");
  for (double l : s.levels)
    Require(l > 0 && l <= 10, top.Name("levels") + " must be relative radiances in (0, 10]");
  s.repeats = top.Integer("repeats", s.repeats);
  Require(s.repeats >= 1 && s.repeats <= 100, top.Name("repeats") + " must be 1..100");
  s.black_reflectance = top.Number("black_reflectance", s.black_reflectance);
  Require(s.black_reflectance >= 0 && s.black_reflectance < 1,
          top.Name("black_reflectance") + " must be in [0, 1)");
  ParsePhotometry(top, s);
  s.blur_sigma = top.Number("blur_sigma", 0);
  Require(s.blur_sigma >= 0 && s.blur_sigma <= 20,
          top.Name("blur_sigma") + " must be in [0, 20] px");
  s.flats = top.Boolean("flats", true);
  s.dark_frame = top.Boolean("dark_frame", true);
  if (top.Has("shift_per_level")) {
    const auto v = top.Numbers("shift_per_level", 2);
    s.shift_per_level = Eigen::Vector2d(v[0], v[1]);
  }
  s.supersample = top.Integer("supersample", s.supersample);
  Require(s.supersample >= 1 && s.supersample <= 16, top.Name("supersample") + " must be 1..16");
  if (s.generator.count > 0) s.views = GeneratePoses(s, top.Name("pose_generator"));
  return s;
}

Scene SceneForView(const Scene& scene, int view) {
  Scene s = scene;
  if (!scene.views.empty()) {
    const ScenePose& p = scene.views.at(static_cast<size_t>(view));
    s.distance = p.distance;
    s.rotation_deg = p.rotation_deg;
    s.offset = p.offset;
  }
  s.views.clear();
  s.generator = PoseGenerator();
  return s;
}

Scene LoadScene(const std::string& path) {
  return ParseScene(io::ReadFile(path), path, std::filesystem::path(path).parent_path().string());
}

}  // namespace orthocal::sim
