#include "camera_start.h"

#include <algorithm>
#include <chrono>
#include <string>
#include <vector>

#include "opencv_initialisation.h"
#include "orthocal/core/error.h"
#include "radial_start.h"
#include "shape_search.h"

namespace orthocal::camera {
namespace {

double ElapsedMs(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

// The views' poses set from the start's; its core, degrees and level degree.
CameraStart FinishStart(std::vector<BoardView>* views, const std::vector<double>& levels,
                        const CameraCalibrationOptions& options, CameraStart out) {
  using model::CoreProjection;
  for (size_t v = 0; v < views->size(); ++v) (*views)[v].pose = out.poses[v];
  LensShape& shape = out.shape;
  if (!options.core && shape.core == CoreProjection::kPinhole &&
      WidestRay(*views) >= kPinholeStartAngle) {
    shape.core = CoreProjection::kEquidistant;
  }
  if (options.core) shape.core = *options.core;
  out.max_level_degree = std::min<int>(2, static_cast<int>(levels.size()) - 1);
  if (options.level_degree && *options.level_degree > out.max_level_degree) {
    throw InputError("level degree " + std::to_string(*options.level_degree) + " needs " +
                     std::to_string(*options.level_degree + 1) + " levels, the views have " +
                     std::to_string(levels.size()));
  }
  shape.degree = options.degree.value_or(shape.core == CoreProjection::kPinhole ? 5 : 7);
  shape.radial = std::max(shape.degree, options.radial_degree.value_or(shape.degree));
  shape.level_degree = std::min(options.level_degree.value_or(0), out.max_level_degree);
  if (options.degree && LensTerms(shape) * 4 > UsedPoints(*views)) {
    throw InputError(
        "degree " + ShapeDegrees(shape) + " has " + std::to_string(LensTerms(shape)) +
        " terms per component; the " + std::to_string(UsedPoints(*views)) +
        " corner observations support at most a quarter as many; lower it or add views");
  }
  return out;
}

// orthocal's own start (radial_start.h) into *out; false, with the reason, when it fails.
bool StartRadially(const std::vector<ViewCorners>& corners, const std::vector<int>& usable,
                   int width, int height, std::vector<BoardView>* views, CameraStart* out,
                   std::string* failure) {
  try {
    const RadialStart s = StartFromRadialModel(corners, width, height);
    for (size_t i = 0; i < usable.size(); ++i) {
      out->poses[static_cast<size_t>(usable[i])] = s.poses[i];
      if (s.posed[i]) continue;
      BoardView& v = (*views)[static_cast<size_t>(usable[i])];
      v.excluded = true;
      v.note =
          "excluded: radial alignment could not place it (its corners on a line through the "
          "image centre)";
    }
    out->gauge.principal_point = s.centre;
    out->initialisation = "orthocal-radial";
    out->initial_rms = s.rms;
    out->note = s.note;
    for (size_t i = 0; i < usable.size(); ++i) {
      const BoardView& v = (*views)[static_cast<size_t>(usable[i])];
      if (!s.posed[i]) out->note += "; view " + v.id + " " + v.note;
    }
    return true;
  } catch (const Error& e) {
    *failure = e.what();
    return false;
  }
}

}  // namespace

std::vector<int> ScreenViews(std::vector<BoardView>* views, const std::string& manifest,
                             std::vector<std::string>* notes) {
  for (BoardView& v : *views) {
    for (const Observation& o : v.obs) {
      if (o.board.z() != 0.0) {
        throw InputError(manifest + ": view " + v.id + " has a board point with board_z " +
                         std::to_string(o.board.z()) +
                         "; the OpenCV initialisation needs a flat target (board_z = 0)");
      }
    }
    if (static_cast<int>(v.obs.size()) < kMinViewCorners || !SpansThePlane(v)) {
      v.excluded = true;
      v.note = "excluded: " + std::to_string(v.obs.size()) + " corners" +
               (static_cast<int>(v.obs.size()) < kMinViewCorners
                    ? " (a pose needs " + std::to_string(kMinViewCorners) + ")"
                    : ", all on one line");
      notes->push_back("view " + v.id + " " + v.note);
    }
  }
  std::vector<int> usable;
  for (size_t v = 0; v < views->size(); ++v) {
    if (!(*views)[v].excluded) usable.push_back(static_cast<int>(v));
  }
  if (usable.size() < 2) {
    throw InputError(manifest + ": " + std::to_string(usable.size()) + " of " +
                     std::to_string(views->size()) + " views have enough corners for a pose (" +
                     std::to_string(kMinViewCorners) +
                     " or more, not on one line); a camera calibration needs at least 2, and 10 or "
                     "more cover a lens well");
  }
  return usable;
}

CameraStart StartCamera(std::vector<BoardView>* views, const std::vector<int>& usable, int width,
                        int height, const std::vector<double>& levels,
                        const CameraCalibrationOptions& options, const Progress& say) {
  using model::CoreProjection;
  CameraStart out;
  out.gauge.level = levels.back();
  out.poses.resize(views->size());
  const auto t0 = std::chrono::steady_clock::now();
  if (options.start_poses) {
    if (options.start_poses->size() != views->size())
      throw InputError("start poses: one per view is needed");
    out.poses = *options.start_poses;
    out.gauge.principal_point = options.start_principal_point.value_or(
        Eigen::Vector2d(0.5 * (width - 1), 0.5 * (height - 1)));
    out.initialisation = "given";
    return FinishStart(views, levels, options, out);
  }
  std::vector<ViewCorners> corners;
  for (int v : usable) corners.push_back((*views)[static_cast<size_t>(v)].Used());
  std::string radial_failure;
  if (options.initialisation == Initialisation::kAuto) {
    say("starting from orthocal's radial model on " + std::to_string(usable.size()) + " views");
    if (StartRadially(corners, usable, width, height, views, &out, &radial_failure)) {
      out.ms = ElapsedMs(t0);
      return FinishStart(views, levels, options, out);
    }
    say("orthocal's radial start failed (" + radial_failure + "); trying OpenCV's");
  }
  say("initialising from OpenCV on " + std::to_string(usable.size()) + " views");
  const OpenCvStart s = [&] {
    try {
      return StartFromOpenCv(corners, width, height, options.initialisation);
    } catch (const InputError& e) {
      // Both starts failed: say why the first did too.
      if (radial_failure.empty()) throw;
      throw InputError("orthocal's radial start failed (" + radial_failure + "), and " + e.what());
    }
  }();
  for (size_t i = 0; i < usable.size(); ++i) out.poses[static_cast<size_t>(usable[i])] = s.poses[i];
  out.gauge.principal_point = s.principal_point;
  out.initialisation = s.model;
  out.initial_rms = s.rms;
  out.note = s.note;
  if (!radial_failure.empty())
    out.note = "orthocal's radial start failed (" + radial_failure + "); " + out.note;
  if (s.model == "opencv-fisheye-4") out.shape.core = CoreProjection::kEquidistant;
  out.ms = ElapsedMs(t0);
  return FinishStart(views, levels, options, out);
}

}  // namespace orthocal::camera
