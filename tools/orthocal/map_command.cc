// orthocal map: maps points through a calibration, forward or inverse, CSV in and out.
#include <cmath>
#include <cstdio>
#include <limits>
#include <memory>
#include <string>

#include "cli_support.h"
#include "orthocal/core/error.h"
#include "orthocal/io/atomic_file.h"
#include "orthocal/io/csv.h"
#include "orthocal/model/calibration_file.h"
#include "orthocal/plane/plane_file.h"

namespace orthocal::cli {
namespace {

struct MapArgs {
  std::string calibration;
  std::string camera;  // one camera of a rig
  bool forward = false;
  bool inverse = false;
  bool project = false;
  bool unproject = false;
  std::string input;
  std::string output;
};

// The index of a named column; -1 when it is absent and not required.
int Column(const io::CsvTable& in, const std::string& path, const std::string& name,
           bool required) {
  const int c = in.Column(name);
  if (c < 0 && required) {
    std::string have;
    for (const std::string& h : in.header) have += (have.empty() ? "" : ", ") + h;
    throw InputError(path + ": no column named " + name + " (the header has " + have + ")");
  }
  return c;
}

// A camera model (many views): camera-frame points to pixels, or pixels to unit rays.
// A plane model's polynomials overflow far beyond their domain: refuse the point rather than write
// a NaN. `row` counts data rows from 0 (the header is line 1).
void RequireFinite(const std::vector<double>& values, const std::string& input, size_t row) {
  for (double v : values) {
    if (!std::isfinite(v)) {
      throw InputError(
          input + ":" + std::to_string(row + 2) +
          ": the point is so far outside the calibrated domain that its map overflows; remove it");
    }
  }
}

int RunCameraMap(const MapArgs& a, const model::CameraModel& m) {
  if (a.forward || a.inverse) {
    throw InputError(
        a.calibration +
        " is a camera model (many views): use --project (x,y,z -> pixel) or --unproject "
        "(pixel -> ray); --forward and --inverse are for the plane model of one board pose");
  }
  if (a.project == a.unproject) throw InputError("give exactly one of --project and --unproject");
  const io::CsvTable in = io::ReadCsv(a.input);
  const int lv = Column(in, a.input, "level", false);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const model::CoverageIndex coverage = model::CoverageIndex::OfViews(m.views);
  io::CsvTable out;
  int failed = 0, uncovered = 0;
  auto level_of = [&](const std::vector<double>& row) {
    const double level = lv >= 0 ? row[static_cast<size_t>(lv)] : m.DefaultLevel();
    if (!std::isfinite(level) || level < m.levels.front() - 1e-9 ||
        level > m.levels.back() + 1e-9) {
      throw InputError(a.input + ": level " + std::to_string(level) +
                       " is outside the calibrated levels [" + std::to_string(m.levels.front()) +
                       ", " + std::to_string(m.levels.back()) + "]");
    }
    return level;
  };
  if (a.project) {
    const int x = Column(in, a.input, "x", true), y = Column(in, a.input, "y", true),
              z = Column(in, a.input, "z", true);
    out.header = {"pixel_x", "pixel_y", "covered"};
    for (const auto& row : in.rows) {
      const Eigen::Vector3d p(row[static_cast<size_t>(x)], row[static_cast<size_t>(y)],
                              row[static_cast<size_t>(z)]);
      const auto pixel = m.Project(p, level_of(row));
      if (!pixel || !pixel->allFinite()) {
        ++failed;
        out.rows.push_back({nan, nan, 0.0});
        continue;
      }
      const bool covered = coverage.Inside(*pixel);
      uncovered += !covered;
      out.rows.push_back({pixel->x(), pixel->y(), covered ? 1.0 : 0.0});
    }
  } else {
    const int px = Column(in, a.input, "pixel_x", true), py = Column(in, a.input, "pixel_y", true);
    out.header = {"ray_x", "ray_y", "ray_z", "covered"};
    for (const auto& row : in.rows) {
      const Eigen::Vector2d pixel(row[static_cast<size_t>(px)], row[static_cast<size_t>(py)]);
      const auto ray = m.Unproject(pixel, level_of(row));
      if (!ray || !ray->allFinite()) {
        ++failed;
        out.rows.push_back({nan, nan, nan, 0.0});
        continue;
      }
      const bool covered = coverage.Inside(pixel);
      uncovered += !covered;
      out.rows.push_back({ray->x(), ray->y(), ray->z(), covered ? 1.0 : 0.0});
    }
  }
  io::WriteFileAtomically(a.output, io::CsvText(out));
  std::printf("orthocal map: %zu points %s; wrote %s\n", out.rows.size(),
              a.project ? "camera frame -> pixel" : "pixel -> unit ray (camera frame)",
              io::Shown(a.output).c_str());
  if (uncovered > 0) {
    std::printf(
        "  warning: %d points lie beyond the views' corners (covered = 0), where the lens model "
        "extrapolates\n",
        uncovered);
  }
  if (failed > 0) {
    std::printf("  warning: %d points could not be mapped (%s): their fields are empty\n", failed,
                a.project ? "at the camera centre, or beyond the core's largest angle"
                          : "no ray leads to that pixel");
  }
  return kExitOk;
}

int RunMap(const MapArgs& a) {
  io::CheckOutputFile(a.output, "-o");
  io::CheckNotAnInput(a.output, a.input);
  io::CheckNotAnInput(a.output, a.calibration);
  const model::CalibrationFile file = LoadCalibrationFor(a.calibration, a.camera);
  if (file.kind() == model::ModelKind::kCamera) return RunCameraMap(a, file.camera());
  if (a.project || a.unproject) {
    throw InputError("--project and --unproject need a camera model (many views); " +
                     a.calibration +
                     " is the plane model of one board pose: use --forward or --inverse");
  }
  if (a.forward == a.inverse) throw InputError("give exactly one of --forward and --inverse");
  const model::PlaneModel& m = file.plane();
  const io::CsvTable in = io::ReadCsv(a.input);
  auto column = [&](const std::string& name, bool required) {
    return Column(in, a.input, name, required);
  };
  io::CsvTable out;
  int outside = 0;
  if (a.forward) {
    const int bx = column("board_x", true), by = column("board_y", true);
    const int lv = column("level", m.levels.size() > 1);
    out.header = {"pixel_x", "pixel_y"};
    if (m.has_intensity()) out.header.push_back("intensity");
    for (const auto& row : in.rows) {
      const double level = lv >= 0 ? row[lv] : m.levels.back();
      const Eigen::Vector3d z = m.Forward(Eigen::Vector3d(row[bx], row[by], level));
      outside += !m.InBoardDomain(row[bx], row[by]) || level < m.level_min - 1e-12 ||
                 level > m.level_max + 1e-12;
      std::vector<double> r = {z.x(), z.y()};
      if (m.has_intensity()) r.push_back(z.z());
      RequireFinite(r, a.input, out.rows.size());
      out.rows.push_back(r);
    }
  } else {
    const bool needs_intensity = m.inverse_inputs.size() == 3;
    const int px = column("pixel_x", true), py = column("pixel_y", true);
    const int in_col = column("intensity", needs_intensity);
    out.header = {"board_x", "board_y"};
    if (m.has_level_inverse()) out.header.push_back("level");
    for (const auto& row : in.rows) {
      const double intensity = in_col >= 0 ? row[in_col] : 0.0;
      const Eigen::Vector3d x = m.Inverse(Eigen::Vector3d(row[px], row[py], intensity));
      // Outside: off the board box, at an intensity outside the calibrated range, or where the
      // forward map does not lead back to the pixel (the inverse extrapolated and folded back).
      const double level = m.has_level_inverse() ? x.z() : m.levels.back();
      const Eigen::Vector3d back = m.Forward(Eigen::Vector3d(x.x(), x.y(), level));
      outside +=
          !m.InBoardDomain(x.x(), x.y()) ||
          (needs_intensity && (intensity < m.intensity_min || intensity > m.intensity_max)) ||
          std::hypot(back.x() - row[px], back.y() - row[py]) > 1.0;
      std::vector<double> r = {x.x(), x.y()};
      if (m.has_level_inverse()) r.push_back(x.z());
      RequireFinite(r, a.input, out.rows.size());
      out.rows.push_back(r);
    }
  }
  io::WriteFileAtomically(a.output, io::CsvText(out));
  std::printf("orthocal map: %zu points %s; wrote %s\n", out.rows.size(),
              a.forward ? "board -> pixel" : "pixel -> board", io::Shown(a.output).c_str());
  if (a.inverse && !m.has_level_inverse()) {
    std::printf(
        "  no level column: this calibration has no level inverse (one level, no dark frame)\n");
  }
  if (outside > 0) {
    std::printf(
        "  warning: %d points lie outside the calibrated domain; their values are extrapolated\n",
        outside);
  }
  return kExitOk;
}

}  // namespace

Command AddMapCommand(CLI::App& app) {
  auto a = std::make_shared<MapArgs>();
  CLI::App* sub = app.add_subcommand(
      "map",
      "Map points through a calibration. --inverse reads pixel_x,pixel_y,intensity and writes "
      "board_x,board_y,level; --forward reads board_x,board_y,level and writes "
      "pixel_x,pixel_y,intensity "
      "(intensity in the images' native DN). A camera model (many views) takes --project or "
      "--unproject instead. "
      "Columns are found by their header names.");
  sub->add_option("calibration", a->calibration, "calib.json from orthocal calibrate")->required();
  AddCameraOption(sub, &a->camera);
  sub->add_flag("--forward", a->forward, "board -> pixel");
  sub->add_flag("--inverse", a->inverse, "pixel -> board");
  sub->add_flag(
      "--project", a->project,
      "Camera model (many views): camera-frame x,y,z (optional level) -> pixel_x,pixel_y,covered");
  sub->add_flag("--unproject", a->unproject,
                "Camera model (many views): pixel_x,pixel_y (optional level) -> unit ray "
                "ray_x,ray_y,ray_z,covered");
  sub->add_option("input", a->input, "CSV with a header row")->required();
  sub->add_option("-o,--output", a->output, "Output CSV")->required();
  sub->footer(
      "Examples:\n"
      "  orthocal map calib.json --inverse pixels.csv -o board.csv       # "
      "pixel_x,pixel_y,intensity -> board, level\n"
      "  orthocal map calib.json --project points.csv -o -              # camera model: x,y,z -> "
      "pixels on stdout");
  return {sub, [a]() { return RunMap(*a); }};
}

}  // namespace orthocal::cli
