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
#include "orthocal/model/calibration_file.h"

namespace orthocal::model {
namespace {

using Json = nlohmann::ordered_json;

Json VectorJson(const Eigen::VectorXd& v) {
  Json a = Json::array();
  for (Eigen::Index i = 0; i < v.size(); ++i) a.push_back(v[i]);
  return a;
}

// A number that JSON can hold: non-finite statistics (an interpolating fit's LOO) become null.
Json Number(double v) { return std::isfinite(v) ? Json(v) : Json(nullptr); }
Json Optional(const std::optional<double>& v) { return v ? Number(*v) : Json(nullptr); }

Json ComponentJson(const ModelComponent& c) {
  const PolynomialMap& map = c.map;
  Json exponents = Json::array();
  for (int i = 0; i < map.exponents().size(); ++i) exponents.push_back(map.exponents().term(i));
  const ComponentStats& s = c.stats;
  Json stats = {{"observations", s.observations},
                {"rms", Number(s.rms)},
                {"max", Number(s.max)},
                {"loo_rms", Number(s.loo_rms)},
                {"loo_max", Number(s.loo_max)},
                {"noise_sigma", Optional(s.noise_sigma)},
                {"outliers_excluded", s.outliers_excluded}};
  return {{"name", c.name},
          {"unit", c.unit},
          {"degrees", c.degrees},
          {"board_total_degree", c.board_total >= 0 ? Json(c.board_total) : Json(nullptr)},
          {"basis", c.basis},
          {"scaling",
           {{"center", VectorJson(map.scaling().center())},
            {"half_range", VectorJson(map.scaling().half_range())}}},
          {"exponents", exponents},
          {"coefficients", VectorJson(map.coefficients().col(0))},
          {"stats", stats}};
}

Json Range(double lo, double hi) { return Json::array({lo, hi}); }

Json OutliersJson(const std::vector<Outlier>& outliers) {
  Json out = Json::array();
  for (const Outlier& o : outliers) {
    out.push_back({{"component", o.component},
                   {"image", o.image},
                   {"tag_id", o.tag_id},
                   {"corner", o.corner},
                   {"board_x", o.board_x},
                   {"board_y", o.board_y},
                   {"level", o.level},
                   {"loo_residual", o.loo_residual},
                   {"robust_sigma", o.sigma}});
  }
  return out;
}

Json ImageJson(int width, int height, int bit_depth) {
  return {{"width", width},
          {"height", height},
          {"bit_depth", bit_depth},
          {"intensity_full_scale", bit_depth == 16 ? 65535 : 255}};
}

Json Vec(const Eigen::Vector2d& v) { return Json::array({v.x(), v.y()}); }

// The core projection and its formulas, for a reader in another language.
Json CoreJson(CoreProjection core) {
  const char* u = "";
  const char* ray = "";
  switch (core) {
    case CoreProjection::kPinhole:
      u = "u = (x / z, y / z) for a camera-frame point p = (x, y, z), z > 0";
      ray = "the ray of u is (u1, u2, 1), normalised";
      break;
    case CoreProjection::kEquidistant:
      u = "u = theta (x, y) / r, r = sqrt(x^2 + y^2), theta = atan2(r, z) (u = (x / z, y / z) in "
          "the limit r -> 0)";
      ray = "the unit ray of u is (sin|u| u / |u|, cos|u|)";
      break;
    case CoreProjection::kStereographic:
      u = "u = 2 (x, y) / (|p| + z) for a camera-frame point p = (x, y, z)";
      ray = "the unit ray of u is (u1, u2, 1 - |u|^2/4) / (1 + |u|^2/4)";
      break;
  }
  return {{"projection", CoreName(core)}, {"u", u}, {"ray", ray}};
}
Json Vec(const Eigen::Vector3d& v) { return Json::array({v.x(), v.y(), v.z()}); }

}  // namespace

std::string ToJson(const PlaneModel& m) {
  Json forward = Json::array(), inverse = Json::array();
  for (const ModelComponent& c : m.forward) forward.push_back(ComponentJson(c));
  for (const ModelComponent& c : m.inverse) inverse.push_back(ComponentJson(c));
  Json h = Json::array();
  for (int r = 0; r < 3; ++r)
    h.push_back({m.board_to_pixel(r, 0), m.board_to_pixel(r, 1), m.board_to_pixel(r, 2)});
  Json j = {{"format", kCalibrationFormat},
            {"version", 1},
            {"pixel_convention", kPixelConvention},
            {"manifest", m.manifest},
            {"image", ImageJson(m.width, m.height, m.bit_depth)},
            {"target", m.target_json.empty() ? Json::object() : Json::parse(m.target_json)},
            {"levels", m.levels},
            {"intensity_source", m.intensity_source},
            {"dark_frame_used", m.dark_used},
            {"estimator",
             {{"method", "orthonormal recursive estimator (Sizov), diagonal weight matrix"},
              {"q", m.q},
              {"cycles", m.cycles},
              {"corner_points", m.corner_points},
              {"observations", m.observations},
              {"complete_lattice", m.complete}}},
            {"domain",
             {{"board_x", Range(m.board_min.x(), m.board_max.x())},
              {"board_y", Range(m.board_min.y(), m.board_max.y())},
              {"level", Range(m.level_min, m.level_max)},
              {"intensity", Range(m.intensity_min, m.intensity_max)}}},
            {"forward", {{"inputs", {"board_x", "board_y", "level"}}, {"components", forward}}},
            {"inverse", {{"inputs", m.inverse_inputs}, {"components", inverse}}},
            {"homography", {{"board_to_pixel", h}}},
            {"outliers", OutliersJson(m.outliers)}};
  return j.dump(2) + "\n";
}

namespace {

Json CameraJson(const CameraModel& m) {
  Json forward = Json::array(), inverse = Json::array();
  for (const ModelComponent& c : m.forward) forward.push_back(ComponentJson(c));
  for (const ModelComponent& c : m.inverse) inverse.push_back(ComponentJson(c));
  Json views = Json::array();
  for (const CameraView& v : m.views) {
    Json hull = Json::array();
    for (const Eigen::Vector2d& p : v.hull) hull.push_back(Vec(p));
    views.push_back({{"id", v.id},
                     {"images", v.images},
                     {"rotation", Vec(v.camera_from_board.rotation)},
                     {"translation", Vec(v.camera_from_board.translation)},
                     {"corners", v.corners},
                     {"rms", Number(v.rms)},
                     {"excluded", v.excluded},
                     {"note", v.note},
                     {"hull", hull}});
  }
  // The pinhole K that P is at the optical axis, for orientation (nothing reads it back).
  Json pinhole = nullptr;
  if (m.forward.size() == 2) {
    Eigen::Matrix2d jac;
    const Eigen::Vector2d c = m.Forward(Eigen::Vector2d::Zero(), m.gauge_level, &jac);
    pinhole = {
        {"fx", jac(0, 0)}, {"fy", jac(1, 1)}, {"cx", c.x()}, {"cy", c.y()}, {"skew", jac(0, 1)}};
  }
  const CameraSummary& s = m.summary;
  Json crosscheck = nullptr;
  if (s.crosscheck_rms)
    crosscheck = {{"rms", Number(*s.crosscheck_rms)},
                  {"max", Number(s.crosscheck_max.value_or(NAN))}};
  Json photometry = nullptr;
  if (m.photometry) {
    const FramePhotometry& p = *m.photometry;
    photometry = {
        {"source", p.white_samples == 0
                       ? "flats of every view, sampled over each view's corner hull"
                   : p.flats == 0 ? "white gaps of every view's captures"
                                  : "flats of the views that have them, white gaps of the others"},
        {"level",
         {{"inputs", {"pixel_x", "pixel_y", "intensity"}},
          {"components", {ComponentJson(p.level)}}}},
        {"intensity",
         {{"inputs", {"pixel_x", "pixel_y", "level"}},
          {"components", {ComponentJson(p.intensity)}}}},
        {"intensity_range", Range(p.intensity_min, p.intensity_max)},
        {"level_range", Range(p.level_min, p.level_max)},
        {"samples", p.samples},
        {"flats", p.flats},
        {"white_samples", p.white_samples},
        {"excluded", p.excluded},
        {"level_rms_relative", Number(p.level_rms)},
        {"level_cv_rms_relative", Number(p.level_cv_rms)},
        {"level_noise_rms_relative", Number(p.level_noise_rms)},
        {"level_error_relative", Number(p.level_error)},
        {"level_cv_by_level_relative",
         p.level_cv_by_level ? Number(*p.level_cv_by_level) : Json(nullptr)},
        {"response_assumed", p.response_assumed},
        {"structure", p.structure},
        {"structure_degrees", {p.structure_pixel_degree, p.structure_intensity_degree}}};
  }
  Json uncertainty = nullptr;
  if (s.uncertainty_center) {
    uncertainty = {{"unit", "px per component, 1 sigma"},
                   {"center", Optional(s.uncertainty_center)},
                   {"corners", Optional(s.uncertainty_corners)},
                   {"covered_median", Optional(s.uncertainty_covered_median)},
                   {"covered_max", Optional(s.uncertainty_covered_max)},
                   {"rotation_deg", Optional(s.uncertainty_rotation_deg)}};
  }
  Json j = {
      {"format", kCalibrationFormat},
      {"version", 2},
      {"model", "camera"},
      {"pixel_convention", kPixelConvention},
      {"camera_frame", "x right, y down, z forward; p_camera = R(rotation) p_board + translation"},
      {"manifest", m.manifest},
      {"image", ImageJson(m.width, m.height, m.bit_depth)},
      {"target", m.target_json.empty() ? Json::object() : Json::parse(m.target_json)},
      {"levels", m.levels},
      {"core", CoreJson(m.core)},
      {"gauge",
       {{"principal_point", Vec(m.principal_point)},
        {"level", m.gauge_level},
        {"rule", "pixel(u = 0, level) = principal_point and d pixel_y / d u1 = 0 there"}}},
      {"pinhole_at_axis", pinhole},
      {"estimator",
       {{"method",
         "orthonormal recursive estimator (Sizov) on the scattered u points, alternating with "
         "the poses"},
        {"q", m.q},
        {"lens_degree", m.lens_degree},
        {"lens_radial_degree", m.lens_radial_degree},
        {"initialisation", s.initialisation},
        {"initial_rms", Number(s.initial_rms)},
        {"iterations", s.iterations}}},
      {"forward", {{"inputs", {"u1", "u2", "level"}}, {"components", forward}}},
      {"inverse", {{"inputs", {"pixel_x", "pixel_y", "level"}}, {"components", inverse}}},
      {"summary",
       {{"rms", Number(s.rms)},
        {"noise_sigma", Optional(s.noise_sigma)},
        {"view_cv_rms", Number(s.view_cv_rms)},
        {"corners", s.corners},
        {"observations", s.observations},
        {"coverage", Number(s.coverage)},
        {"round_trip",
         {{"polynomial_rms", Number(s.round_trip_rms)},
          {"polynomial_max", Number(s.round_trip_max)},
          {"newton_max", Number(s.newton_max)}}},
        {"crosscheck", crosscheck},
        {"projection_uncertainty", uncertainty}}},
      {"photometry", photometry},
      {"views", views},
      {"outliers", OutliersJson(m.outliers)}};
  return j;
}

Json PoseJson(const ViewPose& p) {
  return {{"rotation", Vec(p.rotation)}, {"translation", Vec(p.translation)}};
}

}  // namespace

std::string ToJson(const CameraModel& m) { return CameraJson(m).dump(2) + "\n"; }

std::string ToJson(const RigModel& rig) {
  Json cameras = Json::array();
  for (const RigModel::Camera& c : rig.cameras) {
    Json covariance = Json::array();
    for (int i = 0; i < 6; ++i) covariance.push_back(VectorJson(c.covariance.row(i).transpose()));
    const double baseline = c.camera_from_reference.translation.norm();
    cameras.push_back({{"id", c.id},
                       {"camera_from_reference", PoseJson(c.camera_from_reference)},
                       {"baseline", baseline},
                       {"angle_deg", c.camera_from_reference.rotation.norm() * 180 / M_PI},
                       {"covariance", covariance},
                       {"moments_shared", c.moments_shared},
                       {"corners", c.corners},
                       {"rms", Number(c.rms)},
                       {"alone_rms", Number(c.alone_rms)},
                       {"calibration", CameraJson(c.model)}});
  }
  Json moments = Json::array();
  for (size_t i = 0; i < rig.moments.size(); ++i) {
    Json m = PoseJson(rig.reference_from_board[i]);
    m["id"] = rig.moments[i];
    moments.push_back(m);
  }
  const Json j = {
      {"format", kCalibrationFormat},
      {"version", 2},
      {"model", "rig"},
      {"pixel_convention", kPixelConvention},
      {"extrinsics_convention",
       "p_camera = R(rotation) p_reference + translation (angle-axis radians, board units); the "
       "reference camera's is the identity. covariance: of (rotation, translation), rad² and "
       "board units²"},
      {"manifest", rig.manifest},
      {"reference", rig.cameras.empty() ? "" : rig.cameras[static_cast<size_t>(rig.reference)].id},
      {"estimate",
       {{"method",
         "each camera alone, then every lens, the extrinsics and one board pose per moment "
         "refined jointly (Ceres); each camera's model made again at that solution"},
        {"rms", Number(rig.rms)},
        {"sigma", Number(rig.sigma)},
        {"iterations", rig.iterations}}},
      {"cameras", cameras},
      {"moments", moments},
      {"notes", rig.notes}};
  return j.dump(2) + "\n";
}

}  // namespace orthocal::model
