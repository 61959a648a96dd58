#include "orthocal/model/calibration_file.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>
#include <variant>

#include <Eigen/LU>
#include <nlohmann/json.hpp>

#include "calibration_format.h"
#include "orthocal/core/error.h"
#include "orthocal/core/text_file.h"
#include "orthocal/json/json_input.h"

namespace orthocal::model {
namespace {

using Json = nlohmann::ordered_json;

// The largest image a calibration may describe (docs/formats.md): what undistort's maps must hold.
constexpr int kMaxModelSide = 65535;
constexpr long long kMaxModelPixels = 1LL << 28;

// Field access with the file and field named in every error.
struct Reader {
  std::string path;
  const Json& At(const Json& j, const std::string& key, const std::string& where) const {
    if (!j.is_object() || !j.contains(key))
      throw InputError(path + ": " + where + key +
                       " is missing; is this a calib.json written by orthocal calibrate?");
    return j.at(key);
  }
  double Number(const Json& j, const std::string& field) const {
    if (!j.is_number() || !std::isfinite(j.get<double>()))
      throw InputError(path + ": " + field + " must be a finite number");
    return j.get<double>();
  }
  Eigen::VectorXd Vector(const Json& j, const std::string& field, int size = -1) const {
    if (!j.is_array() || (size >= 0 && static_cast<int>(j.size()) != size)) {
      throw InputError(path + ": " + field + " must be an array of " +
                       (size >= 0 ? std::to_string(size) + " " : "") + "numbers");
    }
    Eigen::VectorXd v(static_cast<Eigen::Index>(j.size()));
    for (size_t i = 0; i < j.size(); ++i)
      v[static_cast<Eigen::Index>(i)] = Number(j[i], field + "[" + std::to_string(i) + "]");
    return v;
  }
  ModelComponent Component(const Json& j, const std::string& where,
                           const std::vector<std::string>& inputs) const {
    ModelComponent c;
    c.name = At(j, "name", where).get<std::string>();
    const std::string w = where + c.name + ".";
    c.unit = At(j, "unit", w).get<std::string>();
    const Json& scaling = At(j, "scaling", w);
    const Eigen::VectorXd center =
        Vector(At(scaling, "center", w + "scaling."), w + "scaling.center");
    const Eigen::VectorXd half =
        Vector(At(scaling, "half_range", w + "scaling."), w + "scaling.half_range");
    const Json& exps = At(j, "exponents", w);
    const Eigen::VectorXd coef = Vector(At(j, "coefficients", w), w + "coefficients");
    if (!exps.is_array() || static_cast<Eigen::Index>(exps.size()) != coef.size()) {
      throw InputError(path + ": " + w +
                       "exponents and coefficients must be arrays of the same length");
    }
    if (static_cast<size_t>(center.size()) != inputs.size() || half.size() != center.size()) {
      throw InputError(path + ": " + w + "scaling must have one center and half_range per input (" +
                       std::to_string(inputs.size()) + ")");
    }
    std::vector<MultiIndex> terms;
    for (const Json& e : exps) {
      if (!e.is_array() || static_cast<int>(e.size()) != center.size()) {
        throw InputError(path + ": " + w + "exponents: every term needs one exponent per input");
      }
      terms.push_back(e.get<MultiIndex>());
    }
    try {
      c.map =
          PolynomialMap(ExponentSet::DownwardClosed(static_cast<int>(center.size()), terms),
                        AxisScaling::FromCenterAndHalfRange(center, half), coef, inputs, {c.name});
    } catch (const InputError& e) {
      throw InputError(path + ": " + w + " " + e.what());
    }
    if (j.contains("degrees") && j["degrees"].is_array())
      c.degrees = j["degrees"].get<std::vector<int>>();
    if (j.contains("board_total_degree") && j["board_total_degree"].is_number_integer())
      c.board_total = j["board_total_degree"].get<int>();
    if (j.contains("basis") && j["basis"].is_string()) c.basis = j["basis"].get<std::string>();
    if (j.contains("stats") && j["stats"].is_object()) {
      const Json& s = j["stats"];
      auto number = [&](const char* key, double* out) {
        if (s.contains(key) && s[key].is_number()) *out = s[key].get<double>();
        if (s.contains(key) && s[key].is_null())
          *out = std::numeric_limits<double>::quiet_NaN();  // not computed
      };
      number("rms", &c.stats.rms);
      number("max", &c.stats.max);
      number("loo_rms", &c.stats.loo_rms);
      number("loo_max", &c.stats.loo_max);
      if (s.contains("noise_sigma") && s["noise_sigma"].is_number())
        c.stats.noise_sigma = s["noise_sigma"].get<double>();
      if (s.contains("observations") && s["observations"].is_number_integer())
        c.stats.observations = s["observations"].get<int>();
      if (s.contains("outliers_excluded") && s["outliers_excluded"].is_number_integer()) {
        c.stats.outliers_excluded = s["outliers_excluded"].get<int>();
      }
      c.loo_rms = c.stats.loo_rms;
    }
    return c;
  }
  std::vector<ModelComponent> Components(const Json& j, const std::string& where,
                                         const std::vector<std::string>& inputs) const {
    std::vector<ModelComponent> out;
    const Json& list = At(j, "components", where);
    if (!list.is_array()) throw InputError(path + ": " + where + "components must be an array");
    for (const Json& c : list) out.push_back(Component(c, where, inputs));
    return out;
  }
  // The calibrated levels: at least one, finite.
  std::vector<double> Levels(const Json& j) const {
    const Eigen::VectorXd v = Vector(At(j, "levels", ""), "levels");
    if (v.size() == 0)
      throw InputError(path +
                       ": levels must list at least one level; recalibrate, or restore the file");
    return std::vector<double>(v.data(), v.data() + v.size());
  }
  std::vector<Outlier> Outliers(const Json& j) const {
    std::vector<Outlier> out;
    if (!j.contains("outliers") || !j["outliers"].is_array()) return out;
    for (const Json& o : j["outliers"]) {
      Outlier x;
      x.component = o.value("component", "");
      x.image = o.value("image", "");
      x.tag_id = o.value("tag_id", -1);
      x.corner = o.value("corner", -1);
      x.board_x = o.value("board_x", 0.0);
      x.board_y = o.value("board_y", 0.0);
      x.level = o.value("level", 0.0);
      x.loo_residual = o.value("loo_residual", 0.0);
      x.sigma = o.value("robust_sigma", 0.0);
      out.push_back(x);
    }
    return out;
  }
};

void ReadImage(const Reader& r, const Json& j, int* width, int* height, int* bit_depth) {
  const Json& image = r.At(j, "image", "");
  auto integer = [&](const char* key) {
    const Json& v = r.At(image, key, "image.");
    if (!v.is_number_integer())
      throw InputError(r.path + ": image." + key + " must be a whole number, got " + v.dump());
    const long long x = v.get<long long>();
    return static_cast<int>(std::clamp<long long>(x, -1, 1LL << 30));
  };
  *width = integer("width");
  *height = integer("height");
  *bit_depth = integer("bit_depth");
  if (*width < 1 || *height < 1 || *width > kMaxModelSide || *height > kMaxModelSide ||
      static_cast<long long>(*width) * *height > kMaxModelPixels) {
    throw InputError(r.path + ": image.width and image.height must be 1.." +
                     std::to_string(kMaxModelSide) + " px, at most " +
                     std::to_string(kMaxModelPixels >> 20) + " Mpx in all");
  }
  if (*bit_depth != 8 && *bit_depth != 16)
    throw InputError(r.path + ": image.bit_depth must be 8 or 16");
}

PlaneModel ReadPlane(const Reader& r, const Json& j) {
  PlaneModel m;
  m.source = r.path;
  ReadImage(r, j, &m.width, &m.height, &m.bit_depth);
  m.levels = r.Levels(j);
  if (j.contains("manifest") && j["manifest"].is_string())
    m.manifest = j["manifest"].get<std::string>();
  if (j.contains("intensity_source") && j["intensity_source"].is_string())
    m.intensity_source = j["intensity_source"].get<std::string>();
  if (j.contains("dark_frame_used") && j["dark_frame_used"].is_boolean())
    m.dark_used = j["dark_frame_used"].get<bool>();
  const Json& fwd = r.At(j, "forward", "");
  const std::vector<std::string> fin =
      r.At(fwd, "inputs", "forward.").get<std::vector<std::string>>();
  m.forward = r.Components(fwd, "forward.", fin);
  const Json& inv = r.At(j, "inverse", "");
  m.inverse_inputs = r.At(inv, "inputs", "inverse.").get<std::vector<std::string>>();
  m.inverse = r.Components(inv, "inverse.", m.inverse_inputs);
  const Json& h = r.At(r.At(j, "homography", ""), "board_to_pixel", "homography.");
  for (int a = 0; a < 3; ++a) {
    for (int b = 0; b < 3; ++b)
      m.board_to_pixel(a, b) = r.Number(h.at(a).at(b), "homography.board_to_pixel");
  }
  const double scale = m.board_to_pixel.cwiseAbs().maxCoeff();
  if (!(scale > 0) || !(std::abs(m.board_to_pixel.determinant()) > 1e-12 * scale * scale * scale)) {
    throw InputError(r.path +
                     ": homography.board_to_pixel is singular (all zero, or of rank < 3); "
                     "recalibrate, or restore "
                     "the file");
  }
  const Json& d = r.At(j, "domain", "");
  m.board_min = {r.Number(r.At(d, "board_x", "domain.").at(0), "domain.board_x"),
                 r.Number(r.At(d, "board_y", "domain.").at(0), "domain.board_y")};
  m.board_max = {r.Number(d["board_x"].at(1), "domain.board_x"),
                 r.Number(d["board_y"].at(1), "domain.board_y")};
  m.level_min = r.Number(r.At(d, "level", "domain.").at(0), "domain.level");
  m.level_max = r.Number(d["level"].at(1), "domain.level");
  m.intensity_min = r.Number(r.At(d, "intensity", "domain.").at(0), "domain.intensity");
  m.intensity_max = r.Number(d["intensity"].at(1), "domain.intensity");
  if (j.contains("target") && j["target"].is_object()) {
    m.target_json = j["target"].dump();
    if (j["target"].contains("units")) m.board_units = j["target"]["units"].get<std::string>();
  }
  if (j.contains("estimator") && j["estimator"].is_object()) {
    const Json& e = j["estimator"];
    m.q = e.value("q", 0.0);
    m.cycles = e.value("cycles", 0);
    m.corner_points = e.value("corner_points", 0);
    m.observations = e.value("observations", 0);
    m.complete = e.value("complete_lattice", false);
  }
  m.outliers = r.Outliers(j);
  if (m.forward.size() < 2 || m.inverse.size() < 2) {
    throw InputError(r.path +
                     ": the forward and inverse maps need at least the pixel_x/pixel_y and "
                     "board_x/board_y components");
  }
  return m;
}

// The camera file's "summary" into `o` (the fields the estimator section left alone).
void ReadCameraSummary(const Json& s, CameraSummary& o) {
  o.rms = s.value("rms", 0.0);
  if (s.contains("noise_sigma") && s["noise_sigma"].is_number())
    o.noise_sigma = s["noise_sigma"].get<double>();
  o.view_cv_rms = s.value("view_cv_rms", 0.0);
  o.corners = s.value("corners", 0);
  o.observations = s.value("observations", 0);
  o.coverage = s.value("coverage", 0.0);
  if (s.contains("round_trip") && s["round_trip"].is_object()) {
    o.round_trip_rms = s["round_trip"].value("polynomial_rms", 0.0);
    o.round_trip_max = s["round_trip"].value("polynomial_max", 0.0);
    o.newton_max = s["round_trip"].value("newton_max", 0.0);
  }
  if (s.contains("crosscheck") && s["crosscheck"].is_object()) {
    o.crosscheck_rms = s["crosscheck"].value("rms", 0.0);
    o.crosscheck_max = s["crosscheck"].value("max", 0.0);
  }
  if (s.contains("projection_uncertainty") && s["projection_uncertainty"].is_object()) {
    const Json& u = s["projection_uncertainty"];
    auto read = [&](const char* key, std::optional<double>* out) {
      if (u.contains(key) && u[key].is_number()) *out = u[key].get<double>();
    };
    read("center", &o.uncertainty_center);
    read("corners", &o.uncertainty_corners);
    read("covered_median", &o.uncertainty_covered_median);
    read("covered_max", &o.uncertainty_covered_max);
    read("rotation_deg", &o.uncertainty_rotation_deg);
  }
}

// The camera file's "photometry": the level and intensity maps over the frame.
FramePhotometry ReadFramePhotometry(const Reader& r, const Json& p) {
  FramePhotometry f;
  const std::vector<ModelComponent> level = r.Components(
      r.At(p, "level", "photometry."), "photometry.level.", {"pixel_x", "pixel_y", "intensity"});
  const std::vector<ModelComponent> intensity =
      r.Components(r.At(p, "intensity", "photometry."), "photometry.intensity.",
                   {"pixel_x", "pixel_y", "level"});
  if (level.size() != 1 || intensity.size() != 1) {
    throw InputError(r.path +
                     ": photometry.level and photometry.intensity each have one component");
  }
  f.level = level[0];
  f.intensity = intensity[0];
  const std::vector<double> ir =
      r.At(p, "intensity_range", "photometry.").get<std::vector<double>>();
  const std::vector<double> lr = r.At(p, "level_range", "photometry.").get<std::vector<double>>();
  if (ir.size() != 2 || lr.size() != 2)
    throw InputError(r.path + ": photometry's ranges are [low, high]");
  f.intensity_min = ir[0], f.intensity_max = ir[1], f.level_min = lr[0], f.level_max = lr[1];
  f.samples = p.value("samples", 0);
  f.flats = p.value("flats", 0);
  f.white_samples = p.value("white_samples", 0);
  f.excluded = p.value("excluded", 0);
  if (p.contains("level_rms_relative") && p["level_rms_relative"].is_number())
    f.level_rms = p["level_rms_relative"].get<double>();
  if (p.contains("level_cv_rms_relative") && p["level_cv_rms_relative"].is_number()) {
    f.level_cv_rms = p["level_cv_rms_relative"].get<double>();
  }
  if (p.contains("level_noise_rms_relative") && p["level_noise_rms_relative"].is_number())
    f.level_noise_rms = p["level_noise_rms_relative"].get<double>();
  if (p.contains("level_error_relative") && p["level_error_relative"].is_number())
    f.level_error = p["level_error_relative"].get<double>();
  if (p.contains("level_cv_by_level_relative") && p["level_cv_by_level_relative"].is_number())
    f.level_cv_by_level = p["level_cv_by_level_relative"].get<double>();
  if (p.contains("response_assumed") && p["response_assumed"].is_boolean())
    f.response_assumed = p["response_assumed"].get<bool>();
  if (p.contains("structure") && p["structure"].is_string())
    f.structure = p["structure"].get<std::string>();
  if (p.contains("structure_degrees") && p["structure_degrees"].is_array() &&
      p["structure_degrees"].size() == 2 && p["structure_degrees"][0].is_number_integer() &&
      p["structure_degrees"][1].is_number_integer()) {
    f.structure_pixel_degree = p["structure_degrees"][0].get<int>();
    f.structure_intensity_degree = p["structure_degrees"][1].get<int>();
  }
  return f;
}

// The camera file's "views": each view's pose, corners and hull.
std::vector<CameraView> ReadCameraViews(const Reader& r, const Json& j) {
  std::vector<CameraView> out;
  const Json& views = r.At(j, "views", "");
  if (!views.is_array()) throw InputError(r.path + ": views must be an array");
  for (size_t i = 0; i < views.size(); ++i) {
    const Json& v = views[i];
    const std::string w = "views[" + std::to_string(i) + "].";
    CameraView view;
    view.id = r.At(v, "id", w).get<std::string>();
    if (v.contains("images") && v["images"].is_array())
      view.images = v["images"].get<std::vector<std::string>>();
    view.camera_from_board.rotation = r.Vector(r.At(v, "rotation", w), w + "rotation", 3);
    view.camera_from_board.translation = r.Vector(r.At(v, "translation", w), w + "translation", 3);
    view.corners = v.value("corners", 0);
    view.rms = v.value("rms", 0.0);
    view.excluded = v.value("excluded", false);
    view.note = v.value("note", "");
    if (v.contains("hull") && v["hull"].is_array()) {
      for (size_t k = 0; k < v["hull"].size(); ++k) {
        const Eigen::VectorXd p = r.Vector(v["hull"][k], w + "hull[" + std::to_string(k) + "]", 2);
        view.hull.emplace_back(p[0], p[1]);
      }
    }
    out.push_back(view);
  }
  return out;
}

CameraModel ReadCamera(const Reader& r, const Json& j) {
  CameraModel m;
  m.source = r.path;
  ReadImage(r, j, &m.width, &m.height, &m.bit_depth);
  m.levels = r.Levels(j);
  if (j.contains("manifest") && j["manifest"].is_string())
    m.manifest = j["manifest"].get<std::string>();
  if (j.contains("target") && j["target"].is_object()) {
    m.target_json = j["target"].dump();
    if (j["target"].contains("units")) m.board_units = j["target"]["units"].get<std::string>();
  }
  const Json& core = r.At(j, "core", "");
  const std::string projection = r.At(core, "projection", "core.").get<std::string>();
  const std::optional<CoreProjection> known = CoreFromName(projection);
  if (!known) {
    throw InputError(
        r.path + ": core.projection '" + projection +
        "' is not known to this orthocal (it reads pinhole, equidistant and stereographic)");
  }
  m.core = *known;
  const Json& gauge = r.At(j, "gauge", "");
  const Eigen::VectorXd pp =
      r.Vector(r.At(gauge, "principal_point", "gauge."), "gauge.principal_point", 2);
  m.principal_point = pp.head<2>();
  m.gauge_level = r.Number(r.At(gauge, "level", "gauge."), "gauge.level");
  if (j.contains("estimator") && j["estimator"].is_object()) {
    const Json& e = j["estimator"];
    m.q = e.value("q", 0.0);
    m.summary.initialisation = e.value("initialisation", "");
    m.summary.initial_rms = e.value("initial_rms", 0.0);
    m.summary.iterations = e.value("iterations", 0);
    m.lens_degree = e.value("lens_degree", 0);
    m.lens_radial_degree = e.value("lens_radial_degree", 0);
  }
  const std::vector<std::string> fin = {"u1", "u2", "level"};
  const Json& fwd = r.At(j, "forward", "");
  if (r.At(fwd, "inputs", "forward.").get<std::vector<std::string>>() != fin) {
    throw InputError(r.path +
                     ": forward.inputs must be [\"u1\", \"u2\", \"level\"] for a camera model");
  }
  m.forward = r.Components(fwd, "forward.", fin);
  const std::vector<std::string> iin = {"pixel_x", "pixel_y", "level"};
  const Json& inv = r.At(j, "inverse", "");
  if (r.At(inv, "inputs", "inverse.").get<std::vector<std::string>>() != iin) {
    throw InputError(
        r.path +
        ": inverse.inputs must be [\"pixel_x\", \"pixel_y\", \"level\"] for a camera model");
  }
  m.inverse = r.Components(inv, "inverse.", iin);
  if (m.forward.size() != 2 || m.forward[0].name != "pixel_x" || m.forward[1].name != "pixel_y") {
    throw InputError(r.path +
                     ": a camera model's forward map has the components pixel_x and pixel_y");
  }
  if (m.inverse.size() != 2 || m.inverse[0].name != "u1" || m.inverse[1].name != "u2") {
    throw InputError(r.path + ": a camera model's inverse map has the components u1 and u2");
  }
  if (j.contains("summary") && j["summary"].is_object()) ReadCameraSummary(j["summary"], m.summary);
  if (j.contains("photometry") && j["photometry"].is_object())
    m.photometry = ReadFramePhotometry(r, j["photometry"]);
  m.views = ReadCameraViews(r, j);
  m.outliers = r.Outliers(j);
  return m;
}

ViewPose ReadPose(const Reader& r, const Json& j, const std::string& where) {
  ViewPose p;
  p.rotation = r.Vector(r.At(j, "rotation", where), where + "rotation", 3);
  p.translation = r.Vector(r.At(j, "translation", where), where + "translation", 3);
  return p;
}

RigModel ReadRig(const Reader& r, const Json& j) {
  RigModel rig;
  rig.source = r.path;
  if (j.contains("manifest") && j["manifest"].is_string())
    rig.manifest = j["manifest"].get<std::string>();
  const Json& cameras = r.At(j, "cameras", "");
  if (!cameras.is_array() || cameras.size() < 2)
    throw InputError(r.path + ": cameras must list the rig's cameras (two or more)");
  const std::string reference = r.At(j, "reference", "").get<std::string>();
  rig.reference = -1;
  for (size_t i = 0; i < cameras.size(); ++i) {
    const std::string where = "cameras[" + std::to_string(i) + "].";
    const Json& c = cameras[i];
    RigModel::Camera cam;
    cam.id = r.At(c, "id", where).get<std::string>();
    for (const RigModel::Camera& other : rig.cameras) {
      if (other.id == cam.id) throw InputError(r.path + ": two cameras are named " + cam.id);
    }
    if (cam.id == reference) rig.reference = static_cast<int>(i);
    cam.camera_from_reference =
        ReadPose(r, r.At(c, "camera_from_reference", where), where + "camera_from_reference.");
    const Json& cov = r.At(c, "covariance", where);
    if (!cov.is_array() || cov.size() != 6)
      throw InputError(r.path + ": " + where + "covariance must be 6 rows of 6 numbers");
    for (int k = 0; k < 6; ++k) {
      cam.covariance.row(k) =
          r.Vector(cov[static_cast<size_t>(k)], where + "covariance[" + std::to_string(k) + "]", 6)
              .transpose();
    }
    cam.moments_shared = c.value("moments_shared", 0);
    cam.corners = c.value("corners", 0);
    if (c.contains("rms") && c["rms"].is_number()) cam.rms = c["rms"].get<double>();
    if (c.contains("alone_rms") && c["alone_rms"].is_number())
      cam.alone_rms = c["alone_rms"].get<double>();
    cam.model = ReadCamera(r, r.At(c, "calibration", where));
    cam.model.source = r.path + " (camera " + cam.id + ")";
    rig.cameras.push_back(std::move(cam));
  }
  if (rig.reference < 0)
    throw InputError(r.path + ": reference '" + reference + "' is none of the rig's cameras");
  if (j.contains("moments") && j["moments"].is_array()) {
    for (size_t i = 0; i < j["moments"].size(); ++i) {
      const Json& m = j["moments"][i];
      const std::string where = "moments[" + std::to_string(i) + "].";
      rig.moments.push_back(r.At(m, "id", where).get<std::string>());
      rig.reference_from_board.push_back(ReadPose(r, m, where));
    }
  }
  if (j.contains("estimate") && j["estimate"].is_object()) {
    const Json& e = j["estimate"];
    if (e.contains("rms") && e["rms"].is_number()) rig.rms = e["rms"].get<double>();
    if (e.contains("sigma") && e["sigma"].is_number()) rig.sigma = e["sigma"].get<double>();
    rig.iterations = e.value("iterations", 0);
  }
  if (j.contains("notes") && j["notes"].is_array())
    rig.notes = j["notes"].get<std::vector<std::string>>();
  return rig;
}

}  // namespace

const RigModel::Camera& RigModel::Find(const std::string& id, const std::string& flag) const {
  for (const Camera& c : cameras) {
    if (c.id == id) return c;
  }
  throw InputError(flag + " " + id + ": " + source + " has the cameras " + Ids() +
                   "; give one of them");
}

std::string RigModel::Ids() const {
  std::string out;
  for (const Camera& c : cameras) out += (out.empty() ? "" : ", ") + c.id;
  return out;
}

ViewPose RigModel::Between(size_t a, size_t b) const {
  // p_b = R_b R_aᵀ (p_a − t_a) + t_b
  const Eigen::Matrix3d ra = cameras[a].camera_from_reference.RotationMatrix();
  const Eigen::Matrix3d rb = cameras[b].camera_from_reference.RotationMatrix();
  const Eigen::Matrix3d r = rb * ra.transpose();
  ViewPose out;
  const Eigen::AngleAxisd aa(r);
  out.rotation = aa.angle() * aa.axis();
  out.translation = cameras[b].camera_from_reference.translation -
                    r * cameras[a].camera_from_reference.translation;
  return out;
}

CalibrationFile LoadCalibration(const std::string& path) {
  const Json j = json::ParseOrdered(ReadTextFile(path), path);
  const Reader r{path};
  if (!j.is_object() || !j.contains("format") || j["format"] != kCalibrationFormat) {
    throw InputError(path + ": not an orthocal calibration (its \"format\" is not \"" +
                     kCalibrationFormat + "\"); write one with orthocal calibrate");
  }
  const int version =
      j.contains("version") && j["version"].is_number_integer() ? j["version"].get<int>() : -1;
  if (version != 1 && version != 2) {
    throw InputError(path + ": calibration version " +
                     (j.contains("version") ? j["version"].dump() : "missing") +
                     " is not supported by this orthocal (it reads versions 1 and 2)");
  }
  CalibrationFile f;
  f.version = version;
  try {
    const std::string model = version == 1 ? "plane"
                              : j.contains("model") && j["model"].is_string()
                                  ? j["model"].get<std::string>()
                                  : "";
    if (model == "plane") {
      f.model = ReadPlane(r, j);
    } else if (model == "camera") {
      f.model = ReadCamera(r, j);
    } else if (model == "rig") {
      f.model = ReadRig(r, j);
    } else {
      throw InputError(path +
                       ": \"model\" must be \"plane\", \"camera\" or \"rig\" in a version 2 "
                       "calibration");
    }
  } catch (const nlohmann::json::exception& e) {
    throw InputError(path + ": a field has the wrong type (" + std::string(e.what()) + ")");
  }
  return f;
}

CalibrationFile LoadCalibration(const std::string& path, const std::string& camera,
                                const std::string& flag) {
  CalibrationFile f = LoadCalibration(path);
  if (camera.empty()) return f;
  if (f.kind() != ModelKind::kRig) {
    throw InputError(flag + " " + camera + ": " + path +
                     " is one camera's calibration, not a rig's; leave " + flag + " out");
  }
  CameraModel one = f.rig().Find(camera, flag).model;
  f.model = std::move(one);
  return f;
}

PlaneModel LoadPlaneCalibration(const std::string& path) {
  CalibrationFile f = LoadCalibration(path);
  if (f.kind() != ModelKind::kPlane) {
    throw InputError(path +
                     ": this is a camera model (many views); this command needs the plane model of "
                     "one board pose "
                     "(calibrate a single-pose manifest)");
  }
  return std::get<PlaneModel>(std::move(f.model));
}

CameraModel LoadCameraCalibration(const std::string& path) {
  CalibrationFile f = LoadCalibration(path);
  if (f.kind() == ModelKind::kRig) {
    throw InputError(path + ": this is a rig of the cameras " + f.rig().Ids() +
                     "; this needs one camera's model: choose it with --camera");
  }
  if (f.kind() != ModelKind::kCamera) {
    throw InputError(path +
                     ": this is a plane model of one board pose; this needs a camera model "
                     "(calibrate a manifest "
                     "with several poses)");
  }
  return std::get<CameraModel>(std::move(f.model));
}

RigModel LoadRigCalibration(const std::string& path) {
  CalibrationFile f = LoadCalibration(path);
  if (f.kind() != ModelKind::kRig) {
    throw InputError(path +
                     ": this is one camera's calibration; this needs a rig's (calibrate "
                     "captures that name their cameras)");
  }
  return std::get<RigModel>(std::move(f.model));
}

}  // namespace orthocal::model
