// orthocal calibrate on a rig: every camera's lens, the extrinsics and one board pose per moment
// (camera/rig_calibration.h) into a rig's calib.json [+ a report per camera].
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <string>
#include <tuple>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "calibrate_support.h"
#include "cli_support.h"
#include "orthocal/camera/frame_photometry.h"
#include "orthocal/camera/rig_calibration.h"
#include "orthocal/core/error.h"
#include "orthocal/core/fixed_text.h"
#include "orthocal/correct/stereo_rectify.h"
#include "orthocal/io/atomic_file.h"
#include "orthocal/model/calibration_file.h"
#include "orthocal/report/rig_report.h"
#include "orthocal/verdict/quality_verdict.h"

namespace orthocal::cli {
namespace {

using Json = CalibrateJson;

// The rig's verdict: the worst of its cameras', each check named by its camera.
verdict::Verdict RigVerdict(const model::RigModel& rig) {
  verdict::Verdict out;
  const std::vector<std::string> order = {"pass", "warn", "fail"};
  auto rank = [&](const std::string& s) {
    return std::find(order.begin(), order.end(), s) - order.begin();
  };
  for (const model::RigModel::Camera& c : rig.cameras) {
    const verdict::Verdict v = verdict::CameraVerdict(c.model);
    if (rank(v.status) > rank(out.status)) out.status = v.status;
    for (verdict::QualityCheck check : v.checks) {
      check.name = c.id + " " + check.name;
      out.checks.push_back(check);
    }
  }
  return out;
}

// A rig's extrinsics in words: baseline and angle with their standard deviations.
struct ExtrinsicsText {
  double baseline = 0, baseline_sd = 0, angle_deg = 0, angle_sd_deg = 0;
  Eigen::Vector3d translation_sd = Eigen::Vector3d::Zero(),
                  rotation_sd_deg = Eigen::Vector3d::Zero();
};
ExtrinsicsText ExtrinsicsOf(const model::RigModel::Camera& c) {
  ExtrinsicsText e;
  const Eigen::Vector3d t = c.camera_from_reference.translation;
  const Eigen::Vector3d r = c.camera_from_reference.rotation;
  e.baseline = t.norm();
  e.angle_deg = r.norm() * 180 / M_PI;
  const Eigen::Matrix3d ct = c.covariance.bottomRightCorner<3, 3>();
  const Eigen::Matrix3d cr = c.covariance.topLeftCorner<3, 3>();
  // Along the baseline's and the rotation axis's own directions (first order).
  if (e.baseline > 0)
    e.baseline_sd = std::sqrt(std::max(0.0, (t / e.baseline).dot(ct * t / e.baseline)));
  if (r.norm() > 0) {
    e.angle_sd_deg = std::sqrt(std::max(0.0, (r / r.norm()).dot(cr * r / r.norm()))) * 180 / M_PI;
  } else {
    e.angle_sd_deg = std::sqrt(std::max(0.0, cr.trace())) * 180 / M_PI;
  }
  e.translation_sd = ct.diagonal().cwiseMax(0.0).cwiseSqrt();
  e.rotation_sd_deg = cr.diagonal().cwiseMax(0.0).cwiseSqrt() * 180 / M_PI;
  return e;
}

// The epipolar check of the rig's first pair (the reference and the next camera), rectified with
// orthocal's models, on the corners both saw at each moment (matched by moment, level, tag and
// corner), the moments the rig left out excepted.
report::RigEpipolar CheckRigPair(const model::RigModel& rig,
                                 const std::vector<camera::RigCameraInput>& inputs,
                                 const std::vector<std::string>& left_out) {
  report::RigEpipolar out;
  const size_t a = static_cast<size_t>(rig.reference), b = a == 0 ? 1 : 0;
  const correct::PairRectification r = correct::RectifyPair(rig, a, b);
  std::map<std::tuple<std::string, double, int, int>, Eigen::Vector2d> in_b;
  for (const detect::CaptureDetection& c : inputs[b].detections.captures) {
    for (const detect::DetectedCorner& k : c.detection.corners)
      in_b[{c.pose, c.level, k.tag_id, k.corner}] = Eigen::Vector2d(k.pixel_x, k.pixel_y);
  }
  std::vector<Eigen::Vector2d> pa, pb;
  for (const detect::CaptureDetection& c : inputs[a].detections.captures) {
    if (std::find(left_out.begin(), left_out.end(), c.pose) != left_out.end()) continue;
    for (const detect::DetectedCorner& k : c.detection.corners) {
      const auto it = in_b.find({c.pose, c.level, k.tag_id, k.corner});
      if (it == in_b.end()) continue;
      pa.emplace_back(k.pixel_x, k.pixel_y);
      pb.push_back(it->second);
    }
  }
  out.pair_checked = true;
  out.left = rig.cameras[a].id;
  out.right = rig.cameras[b].id;
  out.check = correct::CheckEpipolar(rig, r, pa, pb);
  return out;
}

void PrintRig(const CalibrateArgs& a, const model::RigModel& rig,
              const std::vector<camera::RigCamera>& cams, const verdict::Verdict& verdict,
              const report::RigEpipolar& epipolar, const std::string& report_index,
              double detect_ms, double fit_ms) {
  const model::RigModel::Camera& ref = rig.cameras[static_cast<size_t>(rig.reference)];
  const std::string units = ref.model.board_units.empty() ? "board units" : ref.model.board_units;
  if (a.json) {
    Json cameras = Json::array();
    for (size_t i = 0; i < rig.cameras.size(); ++i) {
      const model::RigModel::Camera& c = rig.cameras[i];
      const ExtrinsicsText e = ExtrinsicsOf(c);
      const camera::CameraCalibration& cal = cams[i].calibration;
      cameras.push_back(
          {{"id", c.id},
           {"core", model::CoreName(c.model.core)},
           {"degree", cal.degree},
           {"radial_degree", cal.radial},
           {"corners", c.corners},
           {"rms", JsonNumber(c.rms)},
           {"alone_rms", JsonNumber(c.alone_rms)},
           {"view_cv_rms", JsonNumber(c.model.summary.view_cv_rms)},
           {"moments_shared", c.moments_shared},
           {"rotation",
            {c.camera_from_reference.rotation.x(), c.camera_from_reference.rotation.y(),
             c.camera_from_reference.rotation.z()}},
           {"translation",
            {c.camera_from_reference.translation.x(), c.camera_from_reference.translation.y(),
             c.camera_from_reference.translation.z()}},
           {"baseline", e.baseline},
           {"baseline_sd", e.baseline_sd},
           {"angle_deg", e.angle_deg},
           {"angle_sd_deg", e.angle_sd_deg}});
    }
    const Json j = {{"calibration", a.output},
                    {"model", "rig"},
                    {"report", report_index.empty() ? Json(nullptr) : Json(report_index)},
                    {"reference", ref.id},
                    {"moments", rig.moments.size()},
                    {"rms", JsonNumber(rig.rms)},
                    {"sigma", JsonNumber(rig.sigma)},
                    {"iterations", rig.iterations},
                    {"cameras", cameras},
                    {"epipolar",
                     {{"left", epipolar.left},
                      {"right", epipolar.right},
                      {"corners", epipolar.check.points},
                      {"vertical_disparity_rms", JsonNumber(epipolar.check.rms)},
                      {"vertical_disparity_median", JsonNumber(epipolar.check.median)},
                      {"vertical_disparity_max", JsonNumber(epipolar.check.max)},
                      {"vertical_disparity_mean", JsonNumber(epipolar.check.mean)}}},
                    {"notes", rig.notes},
                    {"verdict", VerdictJson(verdict)},
                    {"timings_ms", {{"detect", detect_ms}, {"fit", fit_ms}}}};
    std::printf("%s\n", j.dump(2).c_str());
    return;
  }
  std::printf("orthocal calibrate: a rig of %zu cameras (%s the reference), %zu moments\n",
              rig.cameras.size(), ref.id.c_str(), rig.moments.size());
  for (size_t i = 0; i < rig.cameras.size(); ++i) {
    const model::RigModel::Camera& c = rig.cameras[i];
    const camera::CameraCalibration& cal = cams[i].calibration;
    std::printf(
        "  %-10s %s core, total degree %d%s; %d corners, RMS %s px in the rig (%s alone), held-out "
        "views %s px\n",
        c.id.c_str(), model::CoreName(c.model.core).c_str(), cal.degree,
        cal.radial > cal.degree ? (" + radial to " + std::to_string(cal.radial)).c_str() : "",
        c.corners, Fixed(c.rms, 4).c_str(), Fixed(c.alone_rms, 4).c_str(),
        Fixed(c.model.summary.view_cv_rms, 4).c_str());
    if (c.model.photometry) {
      std::printf(
          "             photometry from %d flats and %d white-gap samples: level error %s %%\n",
          c.model.photometry->flats, c.model.photometry->white_samples,
          Fixed(100 * c.model.photometry->level_error, 3).c_str());
    } else if (!cal.photometry_note.empty()) {
      std::printf("             photometry none: %s\n", cal.photometry_note.c_str());
    }
  }
  for (size_t i = 0; i < rig.cameras.size(); ++i) {
    if (static_cast<int>(i) == rig.reference) continue;
    const model::RigModel::Camera& c = rig.cameras[i];
    const ExtrinsicsText e = ExtrinsicsOf(c);
    const Eigen::Vector3d& t = c.camera_from_reference.translation;
    const Eigen::Vector3d& r = c.camera_from_reference.rotation;
    std::printf(
        "  %s from %s: baseline %s ± %s %s, rotation %s ± %s deg (%d shared moments)\n"
        "      translation (%s, %s, %s) ± (%s, %s, %s) %s\n"
        "      rotation vector (%s, %s, %s) ± (%s, %s, %s) deg\n",
        c.id.c_str(), ref.id.c_str(), Fixed(e.baseline, 6).c_str(), Fixed(e.baseline_sd, 6).c_str(),
        units.c_str(), Fixed(e.angle_deg, 4).c_str(), Fixed(e.angle_sd_deg, 4).c_str(),
        c.moments_shared, Fixed(t.x(), 6).c_str(), Fixed(t.y(), 6).c_str(), Fixed(t.z(), 6).c_str(),
        Fixed(e.translation_sd.x(), 6).c_str(), Fixed(e.translation_sd.y(), 6).c_str(),
        Fixed(e.translation_sd.z(), 6).c_str(), units.c_str(), Fixed(r.x() * 180 / M_PI, 4).c_str(),
        Fixed(r.y() * 180 / M_PI, 4).c_str(), Fixed(r.z() * 180 / M_PI, 4).c_str(),
        Fixed(e.rotation_sd_deg.x(), 4).c_str(), Fixed(e.rotation_sd_deg.y(), 4).c_str(),
        Fixed(e.rotation_sd_deg.z(), 4).c_str());
  }
  std::printf(
      "  joint      every lens, the extrinsics and %zu board poses refined at once: RMS %s px, "
      "sigma %s px, %d iterations; uncertainties 1 sigma\n",
      rig.moments.size(), Fixed(rig.rms, 4).c_str(), Fixed(rig.sigma, 4).c_str(), rig.iterations);
  if (epipolar.check.points > 0) {
    std::printf(
        "  rectified  %s and %s by orthocal's models: the %d corners both saw at a moment lie "
        "%s px RMS apart in rows (median %s, max %s, mean %+.4f; their detection noise is in it)\n",
        epipolar.left.c_str(), epipolar.right.c_str(), epipolar.check.points,
        Fixed(epipolar.check.rms, 4).c_str(), Fixed(epipolar.check.median, 4).c_str(),
        Fixed(epipolar.check.max, 4).c_str(), epipolar.check.mean);
  }
  for (const std::string& n : rig.notes) std::printf("  note       %s\n", n.c_str());
  PrintVerdict(verdict);
  std::printf("  detection %.0f ms, calibration %.0f ms\n", detect_ms, fit_ms);
  std::printf("wrote %s\n", io::Shown(a.output).c_str());
  if (!report_index.empty()) std::printf("wrote the report %s\n", report_index.c_str());
}

}  // namespace

int RunRigCalibration(const CalibrateArgs& a, const detect::ManifestDetection& d,
                      const detect::CaptureManifest& manifest, double detect_ms) {
  camera::RigCalibrationOptions o;
  o.camera = CameraOptionsOf(a);
  std::vector<camera::RigCameraInput> inputs;
  for (auto& [id, one] : detect::SplitByCamera(d)) inputs.push_back({id, std::move(one)});
  if (!a.reference.empty()) {
    const auto it =
        std::find_if(inputs.begin(), inputs.end(),
                     [&](const camera::RigCameraInput& c) { return c.id == a.reference; });
    if (it == inputs.end()) {
      std::string ids;
      for (const camera::RigCameraInput& c : inputs) ids += (ids.empty() ? "" : ", ") + c.id;
      throw InputError("--reference " + a.reference + ": the rig's cameras are " + ids);
    }
    o.reference = static_cast<int>(it - inputs.begin());
  }
  const bool tty = isatty(fileno(stderr));
  const auto t1 = std::chrono::steady_clock::now();
  const auto say = [&](const std::string& m) {
    if (tty)
      std::fprintf(stderr, "orthocal calibrate [%6.2f s]: %s\n", MsSince(t1) / 1000, m.c_str());
  };
  camera::RigCalibration rig = camera::CalibrateRig(inputs, o, say);
  // Each camera's photometry over its frame, from its own flats (or its captures' white gaps).
  for (size_t c = 0; c < rig.cameras.size(); ++c) {
    detect::CaptureManifest own = manifest;
    own.captures.clear();
    own.flats.clear();
    for (const detect::ManifestImage& m : manifest.captures) {
      if (m.camera == rig.cameras[c].id) own.captures.push_back(m);
    }
    for (const detect::ManifestImage& f : manifest.flats) {
      if (f.camera == rig.cameras[c].id) own.flats.push_back(f);
    }
    camera::AddFramePhotometry(own, inputs[c].detections, &rig.cameras[c].calibration,
                               [&](const std::string& m) { say(rig.cameras[c].id + ": " + m); });
  }
  const double fit_ms = MsSince(t1);
  const model::RigModel m = camera::RigModelOf(rig, a.manifest);
  io::WriteFileAtomically(a.output, model::ToJson(m));
  const verdict::Verdict verdict = RigVerdict(m);
  const report::RigEpipolar epipolar = CheckRigPair(m, inputs, rig.inconsistent_moments);
  std::string report_index;
  if (!a.report.empty()) {
    std::vector<verdict::Verdict> verdicts;
    for (const model::RigModel::Camera& c : m.cameras)
      verdicts.push_back(verdict::CameraVerdict(c.model));
    report_index = report::WriteRigReport(a.report, rig, m, verdict, verdicts, epipolar);
  }
  PrintRig(a, m, rig.cameras, verdict, epipolar, report_index, detect_ms, fit_ms);
  return kExitOk;
}

}  // namespace orthocal::cli
