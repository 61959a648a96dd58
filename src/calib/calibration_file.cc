#include "orthocal/calib/calibration_file.h"

#include <cmath>
#include <limits>

#include <nlohmann/json.hpp>

#include "orthocal/core/error.h"
#include "orthocal/io/atomic_file.h"

namespace orthocal::calib {
namespace {

using Json = nlohmann::ordered_json;

constexpr const char* kFormat = "orthocal-calibration";
constexpr int kVersion = 1;

Json VectorJson(const Eigen::VectorXd& v) {
  Json a = Json::array();
  for (Eigen::Index i = 0; i < v.size(); ++i) a.push_back(v[i]);
  return a;
}

// A number that JSON can hold: non-finite statistics (an interpolating fit's LOO) become null.
Json Number(double v) { return std::isfinite(v) ? Json(v) : Json(nullptr); }

Json ComponentJson(const FittedComponent& c) {
  const PolynomialMap& map = c.fit.map();
  Json exponents = Json::array();
  for (int i = 0; i < map.exponents().size(); ++i) exponents.push_back(map.exponents().term(i));
  const ComponentDiagnostics& d = c.fit.diagnostics()[0];
  Json stats = {{"observations", c.fit.observations()},
                {"rms", Number(d.rms)},
                {"max", Number(d.max_abs)},
                {"loo_rms", Number(c.loo_rms)},
                {"loo_max", Number(c.loo_max)},
                {"noise_sigma", d.noise_sigma ? Number(*d.noise_sigma) : Json(nullptr)},
                {"outliers_excluded", c.outliers}};
  return {{"name", c.name},
          {"unit", c.unit},
          {"degrees", c.degrees},
          {"board_total_degree", c.board_total >= 0 ? Json(c.board_total) : Json(nullptr)},
          {"basis", c.fit.basis().is_tensor() ? "tensor" : "general"},
          {"scaling", {{"center", VectorJson(map.scaling().center())}, {"half_range", VectorJson(map.scaling().half_range())}}},
          {"exponents", exponents},
          {"coefficients", VectorJson(map.coefficients().col(0))},
          {"stats", stats}};
}

Json Range(double lo, double hi) { return Json::array({lo, hi}); }

// Field access with the file and field named in every error.
struct Reader {
  std::string path;
  const Json& At(const Json& j, const std::string& key, const std::string& where) const {
    if (!j.is_object() || !j.contains(key)) throw InputError(path + ": " + where + key + " is missing; is this a calib.json written by orthocal calibrate?");
    return j.at(key);
  }
  double Number(const Json& j, const std::string& field) const {
    if (!j.is_number() || !std::isfinite(j.get<double>())) throw InputError(path + ": " + field + " must be a finite number");
    return j.get<double>();
  }
  Eigen::VectorXd Vector(const Json& j, const std::string& field) const {
    if (!j.is_array()) throw InputError(path + ": " + field + " must be an array of numbers");
    Eigen::VectorXd v(static_cast<Eigen::Index>(j.size()));
    for (size_t i = 0; i < j.size(); ++i) v[static_cast<Eigen::Index>(i)] = Number(j[i], field + "[" + std::to_string(i) + "]");
    return v;
  }
  ModelComponent Component(const Json& j, const std::string& where, const std::vector<std::string>& inputs) const {
    ModelComponent c;
    c.name = At(j, "name", where).get<std::string>();
    const std::string w = where + c.name + ".";
    c.unit = At(j, "unit", w).get<std::string>();
    const Json& scaling = At(j, "scaling", w);
    const Eigen::VectorXd center = Vector(At(scaling, "center", w + "scaling."), w + "scaling.center");
    const Eigen::VectorXd half = Vector(At(scaling, "half_range", w + "scaling."), w + "scaling.half_range");
    const Json& exps = At(j, "exponents", w);
    const Eigen::VectorXd coef = Vector(At(j, "coefficients", w), w + "coefficients");
    if (!exps.is_array() || static_cast<Eigen::Index>(exps.size()) != coef.size()) {
      throw InputError(path + ": " + w + "exponents and coefficients must be arrays of the same length");
    }
    std::vector<MultiIndex> terms;
    for (const Json& e : exps) {
      if (!e.is_array() || static_cast<int>(e.size()) != center.size()) {
        throw InputError(path + ": " + w + "exponents: every term needs one exponent per input");
      }
      terms.push_back(e.get<MultiIndex>());
    }
    try {
      c.map = PolynomialMap(ExponentSet::DownwardClosed(static_cast<int>(center.size()), terms),
                            AxisScaling::FromCenterAndHalfRange(center, half), coef, inputs, {c.name});
    } catch (const InputError& e) {
      throw InputError(path + ": " + w + " " + e.what());
    }
    if (j.contains("stats") && j["stats"].contains("loo_rms") && j["stats"]["loo_rms"].is_number()) {
      c.loo_rms = j["stats"]["loo_rms"].get<double>();
    }
    return c;
  }
};

}  // namespace

std::string ToJson(const Calibration& cal) {
  Json forward = Json::array(), inverse = Json::array();
  for (const FittedComponent& c : cal.forward) forward.push_back(ComponentJson(c));
  for (const FittedComponent& c : cal.inverse) inverse.push_back(ComponentJson(c));
  Json h = Json::array();
  for (int r = 0; r < 3; ++r) h.push_back({cal.board_to_pixel(r, 0), cal.board_to_pixel(r, 1), cal.board_to_pixel(r, 2)});
  const CalibrationModel model = ModelOf(cal);
  Json outliers = Json::array();
  for (const Outlier& o : cal.outliers) {
    outliers.push_back({{"component", o.component}, {"image", o.image}, {"tag_id", o.tag_id}, {"corner", o.corner},
                        {"board_x", o.board_x}, {"board_y", o.board_y}, {"level", o.level},
                        {"loo_residual", o.loo_residual}, {"robust_sigma", o.sigma}});
  }
  Json j = {{"format", kFormat},
            {"version", kVersion},
            {"pixel_convention", "OpenCV: (0,0) is the centre of the top-left pixel"},
            {"manifest", cal.manifest},
            {"image", {{"width", cal.width}, {"height", cal.height}, {"bit_depth", cal.bit_depth},
                       {"intensity_full_scale", cal.bit_depth == 16 ? 65535 : 255}}},
            {"target", Json::parse(target::ToJson(cal.target))},
            {"levels", cal.levels},
            {"intensity_source", cal.intensity_source},
            {"dark_frame_used", cal.dark_used},
            {"estimator", {{"method", "orthonormal recursive estimator (Sizov), diagonal weight matrix"},
                           {"q", cal.q},
                           {"cycles", cal.cycles},
                           {"corner_points", cal.corner_points},
                           {"observations", cal.observations},
                           {"complete_lattice", cal.complete}}},
            {"domain", {{"board_x", Range(model.board_min.x(), model.board_max.x())},
                        {"board_y", Range(model.board_min.y(), model.board_max.y())},
                        {"level", Range(model.level_min, model.level_max)},
                        {"intensity", Range(model.intensity_min, model.intensity_max)}}},
            {"forward", {{"inputs", {"board_x", "board_y", "level"}}, {"components", forward}}},
            {"inverse", {{"inputs", cal.inverse_inputs}, {"components", inverse}}},
            {"homography", {{"board_to_pixel", h}}},
            {"outliers", outliers}};
  return j.dump(2) + "\n";
}

Eigen::Vector3d CalibrationModel::Forward(const Eigen::Vector3d& x) const {
  Eigen::Vector3d z(0, 0, 0);
  for (size_t i = 0; i < forward.size() && i < 3; ++i) z[static_cast<Eigen::Index>(i)] = forward[i].map.Evaluate(x)[0];
  return z;
}

Eigen::Vector3d CalibrationModel::Inverse(const Eigen::Vector3d& y) const {
  const Eigen::VectorXd in = inverse_inputs.size() == 3 ? Eigen::VectorXd(y) : Eigen::VectorXd(y.head(2));
  Eigen::Vector3d x(0, 0, std::numeric_limits<double>::quiet_NaN());
  for (size_t i = 0; i < inverse.size() && i < 3; ++i) x[static_cast<Eigen::Index>(i)] = inverse[i].map.Evaluate(in)[0];
  return x;
}

bool CalibrationModel::InBoardDomain(double bx, double by, double margin) const {
  const Eigen::Vector2d pad = margin * (board_max - board_min);
  return bx >= board_min.x() - pad.x() && bx <= board_max.x() + pad.x() && by >= board_min.y() - pad.y() &&
         by <= board_max.y() + pad.y();
}

CalibrationModel ModelOf(const Calibration& cal) {
  CalibrationModel m;
  m.source = cal.manifest;
  m.width = cal.width, m.height = cal.height, m.bit_depth = cal.bit_depth;
  m.levels = cal.levels;
  m.board_to_pixel = cal.board_to_pixel;
  m.inverse_inputs = cal.inverse_inputs;
  m.board_units = cal.target.units;
  for (const FittedComponent& c : cal.forward) m.forward.push_back({c.name, c.unit, c.fit.map(), c.loo_rms});
  for (const FittedComponent& c : cal.inverse) m.inverse.push_back({c.name, c.unit, c.fit.map(), c.loo_rms});
  // The domain: the geometric forward's input box (the corners), the capture levels, and the
  // intensities the inverse was fitted on.
  const AxisScaling& s = cal.forward[0].fit.map().scaling();
  m.board_min = (s.center() - s.half_range()).head(2);
  m.board_max = (s.center() + s.half_range()).head(2);
  m.level_min = cal.levels.front();
  m.level_max = cal.levels.back();
  if (cal.dark_used) m.level_min = 0.0;
  if (cal.inverse_inputs.size() == 3) {
    const AxisScaling& si = cal.inverse[0].fit.map().scaling();
    const AxisScaling& sl = cal.inverse.size() > 2 ? cal.inverse[2].fit.map().scaling() : si;
    m.intensity_min = sl.center()[2] - sl.half_range()[2];
    m.intensity_max = sl.center()[2] + sl.half_range()[2];
  }
  return m;
}

CalibrationModel LoadCalibration(const std::string& path) {
  const std::string text = io::ReadFile(path);
  Json j;
  try {
    j = Json::parse(text);
  } catch (const nlohmann::json::exception& e) {
    throw InputError(path + ": not valid JSON (" + std::string(e.what()) + ")");
  }
  const Reader r{path};
  if (!j.is_object() || !j.contains("format") || j["format"] != kFormat) {
    throw InputError(path + ": not an orthocal calibration (its \"format\" is not \"" + kFormat + "\"); write one with orthocal calibrate");
  }
  if (!j.contains("version") || !j["version"].is_number_integer() || j["version"].get<int>() != kVersion) {
    throw InputError(path + ": calibration version " + (j.contains("version") ? j["version"].dump() : "missing") +
                     " is not supported by this orthocal (it reads version 1)");
  }
  CalibrationModel m;
  m.source = path;
  try {
    const Json& image = r.At(j, "image", "");
    m.width = r.At(image, "width", "image.").get<int>();
    m.height = r.At(image, "height", "image.").get<int>();
    m.bit_depth = r.At(image, "bit_depth", "image.").get<int>();
    m.levels = r.At(j, "levels", "").get<std::vector<double>>();
    const Json& fwd = r.At(j, "forward", "");
    const std::vector<std::string> fin = r.At(fwd, "inputs", "forward.").get<std::vector<std::string>>();
    for (const Json& c : r.At(fwd, "components", "forward.")) m.forward.push_back(r.Component(c, "forward.", fin));
    const Json& inv = r.At(j, "inverse", "");
    m.inverse_inputs = r.At(inv, "inputs", "inverse.").get<std::vector<std::string>>();
    for (const Json& c : r.At(inv, "components", "inverse.")) m.inverse.push_back(r.Component(c, "inverse.", m.inverse_inputs));
    const Json& h = r.At(r.At(j, "homography", ""), "board_to_pixel", "homography.");
    for (int a = 0; a < 3; ++a) {
      for (int b = 0; b < 3; ++b) m.board_to_pixel(a, b) = r.Number(h.at(a).at(b), "homography.board_to_pixel");
    }
    const Json& d = r.At(j, "domain", "");
    m.board_min = {r.Number(r.At(d, "board_x", "domain.").at(0), "domain.board_x"), r.Number(r.At(d, "board_y", "domain.").at(0), "domain.board_y")};
    m.board_max = {r.Number(d["board_x"].at(1), "domain.board_x"), r.Number(d["board_y"].at(1), "domain.board_y")};
    m.level_min = r.Number(r.At(d, "level", "domain.").at(0), "domain.level");
    m.level_max = r.Number(d["level"].at(1), "domain.level");
    m.intensity_min = r.Number(r.At(d, "intensity", "domain.").at(0), "domain.intensity");
    m.intensity_max = r.Number(d["intensity"].at(1), "domain.intensity");
    if (j.contains("target") && j["target"].contains("units")) m.board_units = j["target"]["units"].get<std::string>();
  } catch (const nlohmann::json::exception& e) {
    throw InputError(path + ": a field has the wrong type (" + std::string(e.what()) + ")");
  }
  if (m.forward.size() < 2 || m.inverse.size() < 2) {
    throw InputError(path + ": the forward and inverse maps need at least the pixel_x/pixel_y and board_x/board_y components");
  }
  return m;
}

}  // namespace orthocal::calib
